"""How often `retarget_stalled` would have fired in an archived protocol record: per flight, the decision maps that
reached their T_cell without bringing the UAV closer to ĝ than it had been before the map, and the longest run of
them (a stall at a wall is one long run: docs/results.md, "A stall at a wall").

    python benchmarks/stalled_maps.py docs/protocol/standard-v3 docs/protocol/standard-v2

Each map's cells are cut from the flight's `route` by `steps_per_map`, which holds only where no move was blocked
(the route lists the cells entered): flights with blocked moves (the savanna's) are left out and counted. Figures
from the record's files: they do not depend on this machine.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path


def stalled_maps(report: dict) -> tuple[int, int]:
    """(maps reached without progress, the longest run of them) of one flight's mission.json."""
    route, goal = report["route"], report["goal"]
    moved, closest, stalled, run, longest = 0, math.dist(route[0], goal), 0, 0, 0
    for steps, reached in zip(report["steps_per_map"], report["reached_per_map"], strict=True):
        before = closest
        closest = min([closest, *(math.dist(cell, goal) for cell in route[moved + 1:moved + 1 + steps])])
        moved += steps
        if reached:
            stalled, run = (stalled + 1, run + 1) if closest >= before else (stalled, 0)
            longest = max(longest, run)
    return stalled, longest


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", nargs="+", help="protocol roots or archives (docs/protocol/standard-v3)")
    parser.add_argument("--run", type=int, default=5, help="list the flights with a run of at least this many")
    args = parser.parse_args()
    for record in args.records:
        maps = stalled = skipped = 0
        for path in sorted(Path(record).glob("*/sequence/*/mission.json")):
            report = json.loads(path.read_text())
            if report["obstacles"]:
                skipped += 1
                continue
            count, longest = stalled_maps(report)
            maps, stalled = maps + len(report["steps_per_map"]), stalled + count
            if longest >= args.run:
                print(f"  {path.parts[-4]} {path.parts[-2]}: {count} of {len(report['steps_per_map'])} maps, "
                      f"longest run {longest}, {'success' if report['success'] else 'failed'}")
        print(f"{record}: {stalled} of {maps} decision maps reached T_cell without progress "
              f"({skipped} flights with blocked moves left out)")


if __name__ == "__main__":
    main()
