"""Does lower visibility cost more? One trained model, frozen, flies F400 clear and under each weather with the
same ε-draws (computer-vision mode), over many draws; prints the steps each weather adds to the clear flight of
the same draw, and heavy weather against light, as mean ± 95 % Student-t interval over the draws.

    python benchmarks/weather_pairs.py runs/<run> --draws 20                    # clear and the paper's six weathers
    python benchmarks/weather_pairs.py runs/<run> --draws 10 --weather fog15,fog30,fog50,fog70   # an intensity sweep
    python benchmarks/weather_pairs.py <root>/ddqn-0 --draws 20 --out ddqn0.jsonl   # resumable: rerun to continue

`<run>` is a training run directory; a protocol job's `<root>/<algo>-<seed>` is one. Draw D flies with seed
10 000 + D under the protocol's mission rules (pipeline/evaluation/jobs.py), so draws 0–2 repeat the standard
preset's weather pairs flight for flight. The model does not learn during these flights: the only difference
between the flights of one draw is what the camera sees.
"""

from __future__ import annotations

import argparse
import json
import re
from collections import defaultdict
from pathlib import Path

import torch

from pipeline.evaluation.jobs import WEATHER_PAIR_SEED, MissionRules, flight
from pipeline.evaluation.mission import MissionSpec
from pipeline.evaluation.reports import fmt, mean_ci
from pipeline.training.agent import load_agent

PAPER_WEATHER = "none,snow15,snow30,dust15,dust30,fog15,fog30"


def _signed(values: list[float]) -> str:
    """`+m ± h` (a difference), as `reports.fmt` writes the unsigned cells."""
    m, half = mean_ci(values)
    return f"{m:+.1f}" if half is None else f"{m:+.1f} ± {half:.1f}"


def fly_pairs(run: Path, draws: range, weathers: list[str], out: Path, rules: MissionRules) -> list[dict]:
    """Fly every (draw, weather) not yet in `out` (one JSON line each) and return all the lines."""
    rows = [json.loads(line) for line in out.read_text().splitlines()] if out.is_file() else []
    done = {(r["draw"], r["weather"]) for r in rows}
    todo = [(d, w) for d in draws for w in weathers if (d, w) not in done]
    if not todo:
        return rows
    _, agent = load_agent(run)
    for draw, weather in todo:
        spec = MissionSpec(f"F400-{weather}", 400.0, weather=weather)
        r = flight(agent, spec, rules, mode="computer_vision", seed=WEATHER_PAIR_SEED + draw, learn=False)
        row = {"draw": draw, "weather": weather, "success": r.success, "steps": r.steps, "maps": r.decision_maps,
               "corrections": r.corrections, "spl": r.spl, "spl_path": r.spl_path, "route": r.route}
        with out.open("a") as f:
            f.write(json.dumps(row) + "\n")
        rows.append(row)
        print(f"draw {draw} {weather}: {'success' if r.success else 'failed'}, {r.steps} steps, SPL {r.spl:.3f}",
              flush=True)
    return rows


def tables(rows: list[dict], weathers: list[str]) -> str:
    """Markdown: each weather against the clear flight of the same draw, then heavy against light."""
    by = defaultdict(dict)
    for r in rows:
        by[r["draw"]][r["weather"]] = r
    lines = ["| weather | draws | steps | steps − clear's (same draw) | costs more than clear | route differs | SPL |",
             "|---|---|---|---|---|---|---|"]
    for w in weathers:
        draws = sorted(d for d in by if w in by[d] and "none" in by[d])
        if not draws:
            continue
        cells = fmt([by[d][w]["steps"] for d in draws], 0), fmt([by[d][w]["spl"] for d in draws], 3)
        if w == "none":
            lines.append(f"| clear | {len(draws)} | {cells[0]} | – | – | – | {cells[1]} |")
            continue
        diff = [by[d][w]["steps"] - by[d]["none"]["steps"] for d in draws]
        more, differs = sum(x > 0 for x in diff), sum(by[d][w]["route"] != by[d]["none"]["route"] for d in draws)
        lines.append(f"| {w} | {len(draws)} | {cells[0]} | {_signed(diff)} | {more}/{len(draws)} | "
                     f"{differs}/{len(draws)} | {cells[1]} |")
    by_kind = defaultdict(list)  # each kind's intensities, lightest first: the lightest against each heavier one
    for w in weathers:
        if match := re.fullmatch(r"([a-z]+)(\d+)", w):
            by_kind[match[1]].append((int(match[2]), w))
    pairs = [(ws[0][1], heavier) for ws in map(sorted, by_kind.values()) for _, heavier in ws[1:]]
    if pairs:
        lines += ["", "| heavier − lighter (same draw) | draws | steps | heavier costs more | same route |",
                  "|---|---|---|---|---|"]
    for light, heavy in pairs:
        draws = sorted(d for d in by if light in by[d] and heavy in by[d])
        if not draws:
            continue
        diff = [by[d][heavy]["steps"] - by[d][light]["steps"] for d in draws]
        same = sum(by[d][heavy]["route"] == by[d][light]["route"] for d in draws)
        lines.append(f"| {heavy} − {light} | {len(draws)} | {_signed(diff)} | {sum(x > 0 for x in diff)}/"
                     f"{len(draws)} | {same}/{len(draws)} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a training run directory")
    parser.add_argument("--draws", default="20", help="N (draws 0..N-1) or A:B (draws A..B-1)")
    parser.add_argument("--weather", default=PAPER_WEATHER, help="weather names; 'none' is the clear flight")
    parser.add_argument("--max-maps", type=int, default=200, help="decision maps before a flight fails (standard)")
    parser.add_argument("--out", type=Path, default=None, help="JSON lines (default: <run>/weather_pairs.jsonl)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    first, _, last = args.draws.rpartition(":")
    draws = range(int(first or 0), int(last))
    weathers = [w for w in args.weather.split(",") if w]
    if "none" not in weathers:
        weathers.insert(0, "none")
    out = args.out or args.run / "weather_pairs.jsonl"
    rows = fly_pairs(args.run, draws, weathers, out, MissionRules(max_decision_maps=args.max_maps))
    print(f"\n{args.run}: F400, computer-vision mode, frozen, draws {draws.start}–{draws.stop - 1}\n")
    print(tables([r for r in rows if r["draw"] in draws], weathers))


if __name__ == "__main__":
    main()
