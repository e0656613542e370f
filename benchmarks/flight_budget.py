"""What a flight budget (`preset.mission.max_flight_time_s`) would cut from an archived protocol record: per job,
the tests and weather pairs that fly past the budget, and the wall time their flights would have stopped short by
(each flight's wall time scaled by the share of its simulated time beyond the budget; the tests after a cut one
would have started from another model, so this projects the cost, not their results).

    python benchmarks/flight_budget.py docs/protocol/standard --budget 3000

Also the longest completed flight, canopy's and the paper's, that a budget must let through. Figures from the
record's files: they do not depend on this machine.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

from pipeline.evaluation import paper_numbers as paper


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", help="a protocol root or archive (docs/protocol/standard)")
    parser.add_argument("--budget", type=float, default=3000.0, help="simulated seconds of flight per test")
    args = parser.parse_args()
    wall, saved, cut = defaultdict(float), defaultdict(float), defaultdict(list)
    longest = (0.0, "")
    for path in sorted(Path(args.root).glob("*/*/*/mission.json")):
        job, kind = path.parts[-4], path.parts[-3]  # <job>/sequence/NN-test or <job>/weather_pairs/draw-test
        r = json.loads(path.read_text())
        wall[job] += r["wall_time_s"]
        if r["success"] and r["sim_time_s"] > longest[0]:
            longest = (r["sim_time_s"], f"{job} {r['mission']} ({kind})")
        if r["sim_time_s"] > args.budget:
            saved[job] += r["wall_time_s"] * (1 - args.budget / r["sim_time_s"])
            cut[job].append(f"{r['mission']}{'' if kind == 'sequence' else ' pair'}"
                            f"{' (completed past it)' if r['success'] else ''}")
    theirs = max((m[0] / 60 if t in paper.SECONDS_TESTS else m[0], t, a)  # minutes; F100's are printed in seconds
                 for t, row in paper.MISSIONS.items() for a, m in row.items() if m is not None)
    print(f"{args.root}, budget {args.budget:.0f} s ({args.budget / 60:.1f} min) of simulated flight per test")
    print(f"longest completed flight: canopy {longest[0] / 60:.1f} min ({longest[1]}); the paper "
          f"{theirs[0]:.2f} min ({theirs[2]}, {theirs[1]})")
    for job in sorted(wall):
        tests = [c for c in cut[job] if " pair" not in c]
        print(f"  {job}: flights {wall[job] / 3600:.2f} h, {saved[job] / 3600:.2f} h of it past the budget: "
              f"{len(tests)} tests ({', '.join(tests) or 'none'}), {len(cut[job]) - len(tests)} weather pairs")
    print(f"all flights {sum(wall.values()) / 3600:.2f} h, of which {sum(saved.values()) / 3600:.2f} h past the budget")


if __name__ == "__main__":
    main()
