"""The paper's tables, rebuilt from a protocol root's files, with the paper's numbers beside ours in every one.

Reads `<root>/<algo>-<seed>/summary.json` (training) and `<root>/<algo>-<seed>/sequence/NN-<test>/mission.json`
(Tests I–X; only finished tests have one), `<root>/<algo>-<seed>/weather_pairs/` (the paired weather flights) and
writes, for each table, `<name>.md` and `<name>.csv` under
`<root>/tables/`, a route-density figure per test, summary.md (tests completed, canopy against the paper), jobs.md
(what is finished, what is missing) and job_costs.md (each job's wall time).

How a cell reads:
- ours is the mean ± the half-width of a 95 % Student-t interval over seeds (one seed: the value alone);
- `x / y` is ours / the paper's (one run per approach in the paper);
- a mission's time, obstacles, predictions, corrections and random are over the flights that reached ĝ only; a test
  no seed completed reads "fail", as the paper prints it; the column "completed" says k of n seeds;
- SPL is over the moves flown, blocked ones included (`envs.metrics.flight_spl`), recomputed from each record's
  success, shortest path and steps, so that records written before it read the same way; "SPL by path" is over
  the cells moved (blocked moves left out). Both are 0 for a failed flight;
- Corrections reads "n/a (masked greedy)" where the greedy step picked among valid moves only (nothing to void);
- steps ÷ optimum (the steps of the decision maps that reached their T_cell over those maps' BFS optima, summed
  over a completed flight; a failed map's steps stop at a cut, so they would pull the ratio below 1) and maps
  failed (decision maps per completed flight that did not reach T_cell) are ours alone, and so is collisions (the
  contacts with scenery or an animal, summed over every flight of the test; multirotor mode);
- missions' time is simulated flight time, in the paper's unit (seconds for F100, minutes elsewhere); training's
  is wall time in minutes on the machine that ran it.
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml
from scipy import stats

from envs.metrics import flight_spl
from pipeline.evaluation import paper_numbers as paper

METHOD_NAMES = {"dqn": "DQN*", "ddqn": "DDQN*", "drqn100": "DRQN*100", "drqn1000": "DRQN*1000", "eddqn": "EDDQN"}
METHOD_ORDER = ("dqn", "ddqn", "drqn100", "drqn1000", "eddqn")
WEATHER_TESTS = ("s15", "d15", "f15", "s30", "d30", "f30")
TEST_ROMAN = {"F100": "I", "F400": "II", "s15": "III", "d15": "IV", "f15": "V", "s30": "VI", "d30": "VII",
              "f30": "VIII", "P400": "IX", "S400": "X"}
MISSION_COLUMNS = (("Obstacles", "obstacles"), ("Predictions", "predictions"), ("Corrections", "corrections"),
                   ("Random", "random"))
FAIL = "fail"
MASKED = "n/a (masked greedy)"  # the greedy step picks among valid moves only: the correction has nothing to void


def flight_spls(report: dict) -> tuple[float, float]:
    """(SPL by the moves flown, SPL by the path) of a mission.json record, from its success, shortest path, steps
    and metres moved (records before `spl_path` existed hold the path-based figure under "spl")."""
    return flight_spl(report["success"], report["shortest_path"], report["steps"], report["path_length"])


def spl_of(report: dict) -> float:
    return flight_spls(report)[0]


def mean_ci(values: Sequence[float]) -> tuple[float, float | None]:
    """The mean and the half-width of its 95 % Student-t interval (None for a single value)."""
    x = np.asarray([float(v) for v in values], dtype=np.float64)
    if len(x) < 2:
        return float(x[0]), None
    return float(x.mean()), float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))


def fmt(values: Sequence[float], digits: int = 1) -> str:
    """`m ± h` over seeds, `m` for one, `–` for none."""
    if not len(values):
        return "–"
    m, half = mean_ci(values)
    return f"{m:.{digits}f}" if half is None else f"{m:.{digits}f} ± {half:.{digits}f}"


def beside(ours: str, theirs) -> str:
    """Ours / the paper's ("fail" where it printed fail, – where it has no number)."""
    theirs = "–" if theirs == "–" else FAIL if theirs is None else theirs
    return f"{ours} / {theirs}"


def collect(root: Path) -> tuple[dict, dict]:
    """(training[algo] = [summary, ...], missions[(algo, test)] = [mission report, ...]) over seeds."""
    training, missions = defaultdict(list), defaultdict(list)
    for summary_path in sorted(Path(root).glob("*/summary.json")):
        summary = json.loads(summary_path.read_text())
        training[summary["algo"]].append(summary)
        masked = greedy_masked(summary_path.parent)
        for mission_path in sorted((summary_path.parent / "sequence").glob("*/mission.json")):
            report = json.loads(mission_path.read_text())
            report["seed"] = summary.get("seed")
            if report.get("greedy_masked") is None:
                report["greedy_masked"] = masked
            missions[(report["algo"], report["mission"])].append(report)
    return training, missions


def greedy_masked(job_dir: Path) -> bool | None:
    """The run's `learner.greedy_masked` from its config.yaml (None where there is none to read)."""
    path = Path(job_dir) / "config.yaml"
    if not path.is_file():
        return None
    learner = (yaml.safe_load(path.read_text()) or {}).get("learner", {})
    return bool(learner.get("greedy_masked", True))  # the key's default since it exists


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


def steps_over_optimum(report: dict) -> float | None:
    """A flight's steps over the BFS optimum of its decision maps that reached T_cell (maps without an optimum
    left out). A failed map ends at the step limit or a loop cut, not at T_cell: its steps measure no route."""
    steps = report.get("steps_per_map", [])
    reached = report.get("reached_per_map", [True] * len(steps))
    pairs = [(s, o) for s, o, ok in zip(steps, report.get("optimal_steps_per_map", []), reached) if o and ok]
    return sum(s for s, _ in pairs) / sum(o for _, o in pairs) if pairs else None


def _time(report: dict, test: str) -> float:
    return report["sim_time_s"] if test in paper.SECONDS_TESTS else report["sim_time_s"] / 60


def _unit(test: str) -> str:
    return "s" if test in paper.SECONDS_TESTS else "min"


def mission_cells(reports: list[dict], method: str, test: str) -> list[str]:
    """completed, time, obstacles, predictions, corrections, random (each ours / paper), SPL, steps ÷ optimum,
    maps failed."""
    ok = [r for r in reports if r["success"]]
    theirs = paper.MISSIONS.get(test, {}).get(method, "–")
    cells = [f"{len(ok)}/{len(reports)}"]
    time_digits = 1 if test in paper.SECONDS_TESTS else 2
    ours_time = fmt([_time(r, test) for r in ok], time_digits) if ok else FAIL
    cells.append(beside(f"{ours_time} {_unit(test)}" if ok else FAIL,
                        theirs if theirs in ("–", None) else f"{theirs[0]:.{time_digits}f} {_unit(test)}"))
    masked = bool(reports) and all(r.get("greedy_masked") for r in reports)
    for i, (_, key) in enumerate(MISSION_COLUMNS):
        ours = MASKED if key == "corrections" and masked else fmt([r[key] for r in ok], 0) if ok else FAIL
        cells.append(beside(ours, theirs if theirs in ("–", None) else theirs[i + 1]))
    cells.append(fmt([spl_of(r) for r in reports], 3))
    cells.append(fmt([flight_spls(r)[1] for r in reports], 3))
    ratios = [x for x in (steps_over_optimum(r) for r in ok) if x is not None]
    cells.append(fmt(ratios, 2))
    cells.append(fmt([r["reached_per_map"].count(False) for r in ok if "reached_per_map" in r], 0))
    cells.append(str(sum(int(r.get("collisions", 0)) for r in reports)))  # every flight's, a failed one's too
    return cells


MISSION_HEADER = ["Method", "Test", "completed", "Time (ours / paper)",
                  *[f"{c} (ours / paper)" for c, _ in MISSION_COLUMNS], "SPL", "SPL by path", "steps ÷ optimum",
                  "maps failed", "collisions"]


def _mission_table(out: Path, missions: dict, name: str, tests: Sequence[str], caption: str) -> Path | None:
    methods = _methods({m for m, _ in missions})
    rows = [[METHOD_NAMES[m], f"{TEST_ROMAN[t]} {t}", *mission_cells(missions[(m, t)], m, t)]
            for t in tests for m in methods if missions.get((m, t))]
    return _write(out, name, MISSION_HEADER, rows, caption) if rows else None


def training_table(out: Path, training: dict) -> Path:
    rows = []
    for m in _methods(training):
        s, p = training[m], paper.TRAINING[m]
        missed = [x["env_steps"] for x in s if not x["reached_criterion"]]
        reached = f"{len(s) - len(missed)}/{len(s)}"
        if missed:
            reached += f" (not reached in {max(missed):,} frames)".replace(",", " ")
        rows.append([METHOD_NAMES[m], len(s), beside(fmt([x["steps_avg"] or 0 for x in s], 2), p[0]),
                     beside(fmt([x["completed"] for x in s], 0), p[1]),
                     beside(fmt([x["reward_avg"] or 0 for x in s], 2), p[2]),
                     beside(fmt([x["time_s"] / 60 for x in s], 1), f"{p[3]:.1f}"), reached,
                     fmt([x["env_steps"] for x in s], 0)])
    return _write(out, "training_forest", ["Approach", "seeds", "Steps (avg)", "Completed", "Reward (avg)",
                                           "Time (min)", "criterion reached", "env steps"], rows,
                  "Table training_forest: training in the forest (computer-vision mode); ours / the paper, ours "
                  "mean ± 95 % t-interval over seeds, our time is wall time on one CPU core")


def completes_all_weather(missions: dict, method: str) -> bool:
    """Flown in all six weather tests by at least one seed, and every flight reached ĝ."""
    return all(missions.get((method, t)) and all(r["success"] for r in missions[(method, t)])
               for t in WEATHER_TESTS)


def ddrn_ours_table(out: Path, missions: dict) -> Path:
    """Table ddrn_ours, built from the approaches that completed all six weather tests (the paper: DRQN*100 and
    EDDQN), not from a fixed pair."""
    chosen = [m for m in _methods({m for m, _ in missions}) if completes_all_weather(missions, m)]
    rows = []
    for t in WEATHER_TESTS:
        for m in chosen:
            r = missions[(m, t)]
            p = paper.DDRN_OURS[t].get(m, ("–", "–", "–"))
            rows.append([TEST_ROMAN[t], METHOD_NAMES[m], beside(fmt([x["steps_avg"] for x in r], 2), p[0]),
                         beside(fmt([x["reward_avg"] for x in r], 4), p[1]),
                         beside(fmt([x["sim_time_s"] / 60 for x in r], 2), p[2]), fmt([spl_of(x) for x in r], 3)])
    names = ", ".join(METHOD_NAMES[m] for m in chosen) or "none"
    return _write(out, "ddrn_ours", ["Test", "Approach", "Steps (avg)", "Reward (avg)", "Time (min)", "SPL"], rows,
                  f"Table ddrn_ours: the approaches that completed all six weather tests on every seed ({names}; "
                  "the paper: DRQN*100 and EDDQN); ours / the paper")


def summary_table(out: Path, training: dict, missions: dict) -> Path:
    """Per approach: seeds, tests flown per seed, tests completed (ours per seed / the paper's), mean SPL.

    Tests completed per seed is the mean over the seeds that have flown all ten, so that a seed still flying does
    not read as failures; where no seed has flown all ten, over the seeds flown so far ("so far")."""
    rows = []
    for m in _methods(training):
        by_seed: dict = {summary.get("seed"): [] for summary in training[m]}
        for (mm, _), reports in missions.items():
            for r in reports if mm == m else ():
                by_seed.setdefault(r.get("seed"), []).append(r)
        full = [rs for rs in by_seed.values() if len(rs) == len(TEST_ROMAN)]
        counted = full or [rs for rs in by_seed.values() if rs]
        ours = float(np.mean([sum(r["success"] for r in rs) for rs in counted])) if counted else 0.0
        theirs = sum(paper.MISSIONS[t][m] is not None for t in TEST_ROMAN)
        flown = " / ".join(str(len(by_seed[seed])) for seed in sorted(by_seed, key=lambda x: (x is None, x)))
        rows.append([METHOD_NAMES[m], len(by_seed), flown,
                     f"{ours:.1f} / {theirs}" + ("" if full or not counted else " (so far)"),
                     "yes" if completes_all_weather(missions, m) else
                     "no" if all(missions.get((m, t)) for t in WEATHER_TESTS) else "not all flown yet",
                     fmt([float(np.mean([spl_of(r) for r in rs])) for rs in by_seed.values() if rs], 3)
                     if counted else "–"])
    return _write(out, "summary", ["Approach", "seeds", "tests flown per seed",
                                   "tests completed per seed (ours / paper, of 10)", "all weather tests completed",
                                   "SPL (mean of the tests flown)"], rows, "Canopy against the paper: Tests I–X")


def collect_pairs(root: Path) -> dict:
    """pairs[algo][(seed, draw)][test] = report, from `<root>/<algo>-<seed>/weather_pairs/<draw>-<test>/`."""
    pairs: dict = defaultdict(lambda: defaultdict(dict))
    for summary_path in sorted(Path(root).glob("*/summary.json")):
        seed = json.loads(summary_path.read_text()).get("seed")
        for path in sorted((summary_path.parent / "weather_pairs").glob("*/mission.json")):
            report = json.loads(path.read_text())
            draw = int(path.parent.name.split("-", 1)[0])
            pairs[report["algo"]][(seed, draw)][report["mission"]] = report
    return pairs


WEATHER_KINDS = (("snow", "s15", "s30"), ("dust", "d15", "d30"), ("fog", "f15", "f30"))


def weather_pair_tables(out: Path, pairs: dict) -> list[Path]:
    """The paired weather comparison: per weather, the steps against the clear F400 of the same model and ε-draw
    and whether the route differs; per kind, whether the heavy weather costs more steps than the light one."""
    rows, order = [], []
    for m in _methods(pairs):
        flights = pairs[m]
        for t in WEATHER_TESTS:
            both = [(f["F400"], f[t]) for f in flights.values() if "F400" in f and t in f]
            if not both:
                continue
            ratios = [w["steps"] / c["steps"] for c, w in both]
            differs = sum(w["route"] != c["route"] for c, w in both)
            rows.append([METHOD_NAMES[m], f"{TEST_ROMAN[t]} {t}", len(both),
                         f"{sum(w['success'] for _, w in both)}/{len(both)}",
                         f"{fmt([c['steps'] for c, _ in both], 0)} → {fmt([w['steps'] for _, w in both], 0)}",
                         fmt(ratios, 2), f"{differs}/{len(both)}", fmt([spl_of(w) for _, w in both], 3)])
        for kind, light, heavy in WEATHER_KINDS:
            both = [(f[light], f[heavy]) for f in flights.values() if light in f and heavy in f]
            if both:
                more = sum(h["steps"] > lt["steps"] for lt, h in both)
                same = sum(h["steps"] == lt["steps"] for lt, h in both)
                order.append([METHOD_NAMES[m], kind, len(both), fmt([lt["steps"] for lt, _ in both], 0),
                              fmt([h["steps"] for _, h in both], 0), f"{more}/{len(both)}", f"{same}/{len(both)}"])
    written = []
    if rows:
        written.append(_write(out, "weather_pairs", ["Method", "Test", "pairs", "completed", "steps, clear → weather",
                                                     "steps ÷ clear's", "route differs from clear", "SPL"], rows,
                              "Weather against the clear F400 of the same trained model and ε-draw (frozen, "
                              "computer-vision mode; pairs = seeds × draws)"))
    if order:
        written.append(_write(out, "weather_order", ["Method", "kind", "pairs", "steps, light (15 %)",
                                                     "steps, heavy (30 %)", "heavy costs more", "same steps"],
                              order, "Heavy weather against light, the same model and ε-draw (the paper: "
                                     "lower visibility costs more time, predictions and corrections)"))
    return written


def jobs_table(out: Path, root: Path, planned: Sequence[str] = ()) -> Path | None:
    """Which jobs of the root have finished, which are still running or failed (with the log to read), and so
    which cells of the other tables are missing; from jobs/<job>/job.json and the job's files. `planned` names the
    jobs the protocol asks for (`<algo>-<seed>`): one that has not started yet reads "not started"."""
    from pipeline.evaluation.jobs import ProtocolJob, finished_pairs, job_status

    rows = []
    for spec in sorted(Path(root).glob("jobs/*/job.json")):
        job = replace(ProtocolJob.from_json(spec.read_text()), root=str(root))  # a root moved, or an archive
        status = job_status(job)
        flown = [t for i, t in enumerate(job.tests) if (job.test_dir(i) / "mission.json").is_file()]
        missing = [t for t in job.tests if t not in flown]
        rows.append([job.name, status["state"], f"{len(flown)}/{len(job.tests)}",
                     f"{finished_pairs(job)}/{len(job.pair_dirs())}", ", ".join(missing) or "–",
                     status.get("why", "") and f"{status['why']} (log: {status['log']})"])
    started = {row[0] for row in rows}
    rows += [[name, "not started", "0/–", "0/–", "all", ""] for name in planned if name not in started]
    rows.sort(key=lambda row: row[0])
    if not rows:
        return None
    return _write(out, "jobs", ["job", "state", "tests flown", "weather pairs", "tests missing", "failure"], rows,
                  "The protocol's jobs: what the tables hold and what they still miss (rerun the command to continue)")


def job_costs_table(out: Path, training: dict, missions: dict, pairs: dict) -> Path | None:
    """What each job has cost so far, in wall time on the machine that ran it (shared with whatever ran beside):
    training (summary.json's `time_s`, summed over its resumes), Tests I–X and the weather pairs (each finished
    flight's `wall_time_s`; a flight killed and flown again counts once), and the total: the measured side of
    docs/distributed.md's cost table. From what `collect` and `collect_pairs` read; jobs still training have no
    summary.json yet and are not listed."""
    rows, total = [], np.zeros(3)
    for m in _methods(training):
        for summary in sorted(training[m], key=lambda x: (x.get("seed") is None, x.get("seed"))):
            seed = summary.get("seed")
            tests = [r["wall_time_s"] / 60 for (mm, _), reports in missions.items() if mm == m
                     for r in reports if r["seed"] == seed]
            flown = [r["wall_time_s"] / 60 for (s, _), draw in pairs.get(m, {}).items() if s == seed
                     for r in draw.values()]
            minutes = np.array([summary["time_s"] / 60, sum(tests), sum(flown)])
            total += minutes
            rows.append([f"{m}-{seed}", f"{minutes[0]:.1f}", summary["env_steps"], len(tests), f"{minutes[1]:.1f}",
                         len(flown), f"{minutes[2]:.1f}", f"{minutes.sum() / 60:.2f}"])
    if not rows:
        return None
    rows.append([f"all {len(rows)} jobs", f"{total[0]:.1f}", "", "", f"{total[1]:.1f}", "", f"{total[2]:.1f}",
                 f"{total.sum() / 60:.2f}"])
    return _write(out, "job_costs", ["job", "training (min)", "training frames", "tests flown", "tests (min)",
                                     "weather pairs flown", "weather pairs (min)", "job so far (h)"], rows,
                  "What each job has cost so far: wall time on the machine that ran it, shared with the jobs beside "
                  "it (one torch thread each)")


def build_tables(root: Path, planned: Sequence[str] = ()) -> list[Path]:
    """Write every table the finished runs under `root` allow; returns the Markdown files. `planned`: the jobs the
    protocol asks for, so that the jobs table lists those not started too."""
    root = Path(root)
    out = root / "tables"
    training, missions = collect(root)
    written = []
    if training:
        written.append(training_table(out, training))
    for name, tests, caption in (
        ("test_sizes", ("F100", "F400"), "Table test_sizes: forest missions without weather (Tests I, II)"),
        ("test_weather", WEATHER_TESTS, "Table test_weather: forest, 400 m, under weather (Tests III–VIII)"),
        ("test_domains", ("P400", "S400"), "Table test_domains: unseen domains, 400 m (Tests IX, X)"),
    ):
        table = _mission_table(out, missions, name, tests, caption + "; ours / the paper, ours mean ± 95 % "
                               "t-interval over the seeds that completed the test")
        if table is not None:
            written.append(table)
    if any(t in WEATHER_TESTS for _, t in missions):
        written.append(ddrn_ours_table(out, missions))
    if training:
        written.append(summary_table(out, training, missions))
    pairs = collect_pairs(root)
    written += weather_pair_tables(out, pairs)
    for table in (jobs_table(out, root, planned), job_costs_table(out, training, missions, pairs)):
        if table is not None:
            written.append(table)
    figures = route_density_figures(missions, out)
    keep = {p.name for p in written} | {p.with_suffix(".csv").name for p in written} | {p.name for p in figures}
    for stale in [*out.glob("*.md"), *out.glob("*.csv"), *out.glob("routes_*.png")]:  # from an earlier build
        if stale.name not in keep:
            stale.unlink()
    return written


def route_density_figures(missions: dict, out: Path) -> list[Path]:
    """Per test: visited-cell density of every method's routes (over seeds), obstacles met as red circles (the
    paper's weather figure); returns the PNG files."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tests = sorted({t for _, t in missions}, key=lambda t: list(TEST_ROMAN).index(t) if t in TEST_ROMAN else 99)
    paths = []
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
        paths.append(out / f"routes_{t}.png")
    return paths
