"""Collection throughput of each collector kind with 1 and 2 workers, and the speed-up 2 ÷ 1.

The forest env (default EnvConfig: the paper's training setting, 84x84 camera, 20 m view) and the acting policy of
training (EDDQN's dual-branch Q-network, ε = 0.1) through `pipeline.collection.collectors.make_collector`, exactly as
`collector=<kind>` builds them. Frames/s are counted over `--batches` batches after `--warmup` batches (which
absorb process start-up, pybullet's first connection and the first tiles); the table gives the median of
`--repeats` (and the range). The load average is printed with each row (it counts this benchmark's own workers
too): on a shared machine, figures move with other people's jobs.

    python benchmarks/collectors.py                       # all kinds (ray if installed), 1 and 2 workers
    python benchmarks/collectors.py --kinds multi_sync distributed-sync --batches 40
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import torch  # noqa: E402

from envs import EnvConfig  # noqa: E402
from envs.factory import EnvFactory  # noqa: E402
from modules import make_policy, make_q_network  # noqa: E402
from pipeline.collection.collectors import make_collector  # noqa: E402
from pipeline.collection.distributed import has_ray  # noqa: E402

KINDS = {  # label: (kind, options)
    "multi_sync": ("multi_sync", {}),
    "multi_async": ("multi_async", {}),
    "distributed-sync": ("distributed", {"sync": True}),
    "distributed-async": ("distributed", {"sync": False}),
    "ray-sync": ("ray", {"sync": True}),
    "ray-async": ("ray", {"sync": False}),
}


def measure(kind: str, options: dict, workers: int, *, frames_per_batch: int, batches: int, warmup: int,
            env: EnvConfig) -> float:
    torch.manual_seed(0)
    policy = make_policy(make_q_network("eddqn"), epsilon=0.1)
    collector = make_collector(kind, EnvFactory(env), policy, frames_per_batch=frames_per_batch, workers=workers,
                               seed=0, options=options if kind == "single" else dict(options, timeout_s=600))
    frames, started, elapsed = 0, None, None
    try:
        for i, batch in enumerate(collector):
            if i == warmup:
                started = time.perf_counter()
            elif i > warmup:
                frames += batch.numel()
            if i == warmup + batches:
                elapsed = time.perf_counter() - started  # before the shutdown, which is not collection
                break
    finally:
        collector.shutdown()
    return frames / elapsed


def spread(rates: list[float]) -> str:
    return f"{statistics.median(rates):.1f} [{min(rates):.0f}–{max(rates):.0f}]"


def load() -> str:
    return "/".join(f"{x:.1f}" for x in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kinds", nargs="+", default=[k for k in KINDS if has_ray() or not k.startswith("ray")],
                        choices=list(KINDS))
    parser.add_argument("--frames-per-batch", type=int, default=32)
    parser.add_argument("--batches", type=int, default=30, help="timed batches per measurement")
    parser.add_argument("--warmup", type=int, default=3, help="untimed batches first")
    parser.add_argument("--repeats", type=int, default=3, help="median of this many measurements (1 and 2 "
                        "workers alternate, so that a burst of someone else's load tends to hit both)")
    parser.add_argument("--small", action="store_true", help="the tests' small forest instead of the default one")
    args = parser.parse_args()
    env = EnvConfig(mission_distance=30, view_distance=10, max_steps=8) if args.small else EnvConfig()

    print(f"{os.cpu_count()} CPUs, torch {torch.__version__}, {args.batches} x {args.frames_per_batch} frames "
          f"timed per measurement, median of {args.repeats}, env {'small' if args.small else 'default'} forest")
    print(f"load average (1/5/15 min) at start: {load()}")
    single = statistics.median(measure("single", {}, 1, frames_per_batch=args.frames_per_batch,
                                       batches=args.batches, warmup=args.warmup, env=env)
                               for _ in range(args.repeats))
    print(f"  single (env in this process, for reference): {single:7.1f} frames/s   (load {load()})", flush=True)
    rows = []
    for label in args.kinds:
        kind, options = KINDS[label]
        rates: dict[int, list[float]] = {1: [], 2: []}
        for _ in range(args.repeats):
            for workers in (1, 2):
                rate = measure(kind, options, workers, frames_per_batch=args.frames_per_batch,
                               batches=args.batches, warmup=args.warmup, env=env)
                rates[workers].append(rate)
                print(f"  {label:<18} {workers} worker(s): {rate:7.1f} frames/s   (load {load()})", flush=True)
        rows.append((label, rates[1], rates[2]))

    print()
    print("| kind | 1 worker (frames/s, median [range]) | 2 workers (frames/s, median [range]) | 2 ÷ 1 |")
    print("|---|---:|---:|---:|")
    print(f"| single (reference) | {single:.1f} | | |")
    ratios = {}
    for label, one, two in rows:
        ratios[label] = statistics.median(two) / statistics.median(one)
        print(f"| {label} | {spread(one)} | {spread(two)} | {ratios[label]:.2f} |")
    best = max(ratios, key=ratios.get)
    print(f"\nbest speed-up: {best} {ratios[best]:.2f}x (goal >= 1.6 on 2 cores); load at end: {load()}")


if __name__ == "__main__":
    main()
