"""Jobs per hour of the protocol's local launcher with 1 worker and with N, side by side in one process.

Each job is a real protocol job of the quick preset's shape (train with images for `--frames` frames, then fly
`--tests` in computer-vision mode, learning online), in a fresh root per worker count, so nothing is skipped. Run
it on a quiet machine: another heavy process halves what it measures.

    python benchmarks/protocol_jobs.py --jobs 4 --workers 2
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import tempfile
import time
from pathlib import Path

from pipeline.evaluation.jobs import MissionRules, ProtocolJob
from pipeline.evaluation.launchers import LauncherConfig, launch

ALGOS = ("ddqn", "dqn", "eddqn", "drqn100")


def cpu_name() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        return next(line.split(":", 1)[1].strip() for line in out.splitlines() if line.startswith("Model name"))
    except (OSError, StopIteration):
        return platform.processor() or "unknown CPU"


def jobs_per_hour(root: Path, count: int, workers: int, frames: int, tests: tuple[str, ...]) -> float:
    overrides = (f"train.max_frames={frames}", "train.min_frames=0", "evaluation.episodes=0", "logger=none")
    rules = MissionRules(mode="computer_vision", max_decision_maps=8, max_steps=40)
    jobs = [ProtocolJob(str(root), ALGOS[i % len(ALGOS)], i // len(ALGOS), overrides, tests, rules)
            for i in range(count)]
    started = time.perf_counter()
    statuses = launch(jobs, LauncherConfig(workers=workers))
    elapsed = time.perf_counter() - started
    failed = [name for name, s in statuses.items() if s["state"] != "done"]
    if failed:
        raise SystemExit(f"jobs {failed} did not finish; see {root}/jobs/<job>/job.log")
    return count / elapsed * 3600


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=4, help="jobs per measurement")
    parser.add_argument("--workers", type=int, default=2, help="local workers of the second measurement")
    parser.add_argument("--frames", type=int, default=512, help="training frames per job")
    parser.add_argument("--tests", type=lambda v: tuple(v.split(",")), default=("F100", "s15", "P400"))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        one = jobs_per_hour(Path(tmp) / "one", args.jobs, 1, args.frames, args.tests)
        many = jobs_per_hour(Path(tmp) / "many", args.jobs, args.workers, args.frames, args.tests)
    print(f"{cpu_name()}: {args.jobs} jobs ({args.frames} frames, tests {','.join(args.tests)}), one torch thread each")
    print(f"  1 worker:  {one:.1f} jobs/h")
    print(f"  {args.workers} workers: {many:.1f} jobs/h  ({many / one:.2f}x)")


if __name__ == "__main__":
    main()
