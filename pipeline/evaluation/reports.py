"""The paper's tables, rebuilt from run directories: mean ± 95 % bootstrap CI over seeds, in the paper's layout.

Reads `<root>/<algo>-<seed>/summary.json` (training) and `<root>/<algo>-<seed>/sequence/NN-<test>/mission.json`
(Tests I–X) and writes, for each table, `<name>.md` and `<name>.csv` under `<root>/tables/`, plus a route-density
figure per test. Tables: training_forest, test_sizes (F100, F400), test_weather (III–VIII), ddrn_ours (DRQN*100
vs EDDQN on III–VIII), test_domains (P, S). Time is simulated flight time for missions, wall time for training.
"""

from __future__ import annotations

import csv
import json
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from torchrl.collectors import bootstrap_estimate

METHOD_NAMES = {"dqn": "DQN*", "ddqn": "DDQN*", "drqn100": "DRQN*100", "drqn1000": "DRQN*1000", "eddqn": "EDDQN"}
METHOD_ORDER = ("dqn", "ddqn", "drqn100", "drqn1000", "eddqn")
WEATHER_TESTS = ("s15", "d15", "f15", "s30", "d30", "f30")
TEST_ROMAN = {"F100": "I", "F400": "II", "s15": "III", "d15": "IV", "f15": "V", "s30": "VI", "d30": "VII",
              "f30": "VIII", "P400": "IX", "S400": "X"}
MISSION_COLUMNS = (("time", "Time (s)", "sim_time_s"), ("obstacles", "Obstacles", "obstacles"),
                   ("predictions", "Predictions", "predictions"), ("corrections", "Corrections", "corrections"),
                   ("random", "Random", "random"))

# The paper's numbers for the comparison (Tables training_forest and test_sizes; EDDQN = "Our approach").
PAPER_TRAINING = {"dqn": (111.38, 142, -24.94, "64.24 min"), "ddqn": (99.53, 190, -21.80, "1.21 h"),
                  "drqn100": (179.84, 310, -42.44, "10.99 h"), "drqn1000": (180.67, 311, -42.62, "11.17 h"),
                  "eddqn": (64.21, 321, -42.42, "4.11 h")}
PAPER_SIZES = {("dqn", "F100"): (362.1, 12, 231, 4, 19), ("ddqn", "F100"): (353.0, 16, 221, 0, 11),
               ("drqn100", "F100"): (350.5, 8, 224, 104, 14), ("drqn1000", "F100"): (1709.4, 28, 1306, 636, 64),
               ("eddqn", "F100"): (368.2, 8, 233, 117, 21), ("dqn", "F400"): (1360.2, 121, 746, 18, 40),
               ("ddqn", "F400"): (1477.2, 156, 749, 403, 37), ("drqn100", "F400"): (1319.4, 119, 786, 288, 40),
               ("drqn1000", "F400"): (1847.4, 158, 1082, 229, 56), ("eddqn", "F400"): (1620.0, 142, 954, 476, 41)}


def mean_ci(values: Sequence[float], seed: int = 0) -> tuple[float, float, float]:
    """Mean and 95 % percentile-bootstrap interval over seeds (TorchRL's `bootstrap_estimate`)."""
    x = torch.tensor([float(v) for v in values], dtype=torch.float64)
    if len(x) == 1:
        return float(x[0]), float(x[0]), float(x[0])
    est = bootstrap_estimate(x, statistic="mean", generator=torch.Generator().manual_seed(seed))
    return float(est["estimate"]), float(est["ci_low"]), float(est["ci_high"])


def fmt(values: Sequence[float], digits: int = 1) -> str:
    if not len(values):
        return "–"
    m, lo, hi = mean_ci(values)
    if len(values) == 1:
        return f"{m:.{digits}f}"
    return f"{m:.{digits}f} ± {max(m - lo, hi - m):.{digits}f}"


def collect(root: Path) -> tuple[dict, dict]:
    """(training[algo] = [summary, ...], missions[(algo, test)] = [mission report, ...]) over seeds."""
    training, missions = defaultdict(list), defaultdict(list)
    for summary_path in sorted(Path(root).glob("*/summary.json")):
        summary = json.loads(summary_path.read_text())
        training[summary["algo"]].append(summary)
        for mission_path in sorted((summary_path.parent / "sequence").glob("*/mission.json")):
            report = json.loads(mission_path.read_text())
            missions[(report["algo"], report["mission"])].append(report)
    return training, missions


def _write(out: Path, name: str, header: Sequence[str], rows: Sequence[Sequence], caption: str) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    with open(out / f"{name}.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)
    lines = [f"**{caption}**", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    (out / f"{name}.md").write_text("\n".join(lines) + "\n")
    return out / f"{name}.md"


def _methods(present) -> list[str]:
    return [m for m in METHOD_ORDER if m in present]


def _mission_row(reports: list[dict]) -> list[str]:
    ok = [r for r in reports if r["success"]]
    cells = [f"{len(ok)}/{len(reports)}"]
    cells += [fmt([r[key] for r in reports], 1 if key == "sim_time_s" else 1) for _, _, key in MISSION_COLUMNS]
    cells.append(fmt([r["spl"] for r in reports], 3))
    return cells


def build_tables(root: Path) -> list[Path]:
    """Write every table the runs under `root` allow; returns the Markdown files."""
    root = Path(root)
    out = root / "tables"
    training, missions = collect(root)
    written = []
    if training:
        rows = []
        for m in _methods(training):
            s = training[m]
            rows.append([METHOD_NAMES[m], len(s), fmt([x["steps_avg"] or 0 for x in s], 2),
                         fmt([x["completed"] for x in s], 1), fmt([x["reward_avg"] or 0 for x in s], 2),
                         fmt([x["time_s"] / 60 for x in s], 1), f"{sum(x['reached_criterion'] for x in s)}/{len(s)}"])
        written.append(_write(out, "training_forest", ["Approach", "seeds", "Steps (avg)", "Completed",
                                                      "Reward (avg)", "Time (min)", "criterion reached"], rows,
                              "Training in the forest (computer-vision mode), mean ± 95 % CI over seeds"))
    header = ["Method", "Test", "success", *[c[1] for c in MISSION_COLUMNS], "SPL"]
    for name, tests, caption in (
        ("test_sizes", ("F100", "F400"), "Forest missions without weather (Tests I, II)"),
        ("test_weather", WEATHER_TESTS, "Forest, 400 m, under weather (Tests III–VIII)"),
        ("test_domains", ("P400", "S400"), "Unseen domains, 400 m (Tests IX, X)"),
    ):
        rows = [[METHOD_NAMES[m], f"{TEST_ROMAN[t]} {t}", *_mission_row(missions[(m, t)])]
                for t in tests for m in _methods({k[0] for k in missions}) if missions.get((m, t))]
        if rows:
            written.append(_write(out, name, header, rows, caption + ", mean ± 95 % CI over seeds"))
    rows = []
    for t in WEATHER_TESTS:
        for m in ("drqn100", "eddqn"):
            reports = missions.get((m, t), [])
            if reports:
                rows.append([TEST_ROMAN[t], METHOD_NAMES[m], fmt([r["steps_avg"] for r in reports], 2),
                             fmt([r["reward_avg"] for r in reports], 4),
                             fmt([r["sim_time_s"] / 60 for r in reports], 2)])
    if rows:
        written.append(_write(out, "ddrn_ours", ["Test", "Approach", "Steps (avg)", "Reward (avg)", "Time (min)"],
                              rows, "DRQN*100 against EDDQN under weather"))
    written.append(comparison(training, missions, out))
    route_density_figures(missions, out)
    return written


def comparison(training: dict, missions: dict, out: Path) -> Path:
    """Our figures beside the paper's, where the paper gives numbers (training table, Tests I and II)."""
    lines = ["**Ours against the paper** (ours: mean over seeds; the paper: one run each)", "",
             "| Approach | Steps avg (ours / paper) | Completed (ours / paper) | Reward avg (ours / paper) |",
             "|---|---|---|---|"]
    for m in _methods(training):
        s, p = training[m], PAPER_TRAINING[m]
        lines.append(f"| {METHOD_NAMES[m]} | {np.mean([x['steps_avg'] or 0 for x in s]):.2f} / {p[0]} | "
                     f"{np.mean([x['completed'] for x in s]):.1f} / {p[1]} | "
                     f"{np.mean([x['reward_avg'] or 0 for x in s]):.2f} / {p[2]} |")
    lines += ["", "| Method | Test | success | Time s (ours / paper) | Obstacles | Predictions | Corrections "
              "| Random |", "|---|---|---|---|---|---|---|---|"]
    for (m, t), p in PAPER_SIZES.items():
        r = missions.get((m, t))
        if not r:
            continue
        def mean(key: str, reports: list[dict] = r) -> float:
            return float(np.mean([x[key] for x in reports]))

        lines.append(f"| {METHOD_NAMES[m]} | {t} | {sum(x['success'] for x in r)}/{len(r)} | "
                     f"{mean('sim_time_s'):.0f} / {p[0]:.0f} | {mean('obstacles'):.0f} / {p[1]} | "
                     f"{mean('predictions'):.0f} / {p[2]} | {mean('corrections'):.0f} / {p[3]} | "
                     f"{mean('random'):.0f} / {p[4]} |")
    out.mkdir(parents=True, exist_ok=True)
    path = out / "comparison.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def route_density_figures(missions: dict, out: Path) -> None:
    """Per test: visited-cell density of every method's routes (over seeds), obstacles met as red circles."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tests = sorted({t for _, t in missions}, key=lambda t: list(TEST_ROMAN).index(t) if t in TEST_ROMAN else 99)
    for t in tests:
        methods = [m for m in METHOD_ORDER if missions.get((m, t))]
        fig, axes = plt.subplots(1, len(methods), figsize=(3.2 * len(methods), 3.4), squeeze=False)
        for ax, m in zip(axes[0], methods):
            reports = missions[(m, t)]
            cells = np.concatenate([np.asarray(r["route"]) for r in reports])
            lo, hi = cells.min(0) - 2, cells.max(0) + 3
            grid = np.zeros(hi - lo)
            np.add.at(grid, tuple((cells - lo).T), 1)
            ax.imshow(np.log1p(grid).T, origin="lower", cmap="magma", extent=(lo[0], hi[0], lo[1], hi[1]))
            blocked = [b for r in reports for b in r["blocked"]]
            if blocked:
                b = np.asarray(blocked) + 0.5
                ax.scatter(b[:, 0], b[:, 1], s=14, facecolors="none", edgecolors="red", linewidths=0.7)
            ok = sum(r["success"] for r in reports)
            ax.set_title(f"{METHOD_NAMES[m]} ({ok}/{len(reports)})", fontsize=9)
            ax.set_xticks([])
            ax.set_yticks([])
        fig.suptitle(f"Test {TEST_ROMAN.get(t, '')} {t}: route density (white: frequent), obstacles met (red)",
                     fontsize=9)
        fig.tight_layout()
        fig.savefig(out / f"routes_{t}.png", dpi=100)
        plt.close(fig)
