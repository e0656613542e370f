"""The paper's training table (Table training_forest) for every algorithm on one env: mean ± 95 % CI over seeds.

Each algorithm is trained with the main recipe's settings (plus the overrides given) once per seed, to the
criterion or the caps, and the paper's columns are averaged over the seeds: steps per episode, completed
episodes, reward per episode, time; plus whether and when the criterion was reached and the greedy evaluation
on an unseen forest. The interval is Student's t (n − 1 degrees of freedom), which for three seeds is wide on
purpose: it is what three seeds can say.

    python benchmarks/training_table.py --seeds 0,1,2 --minutes 5 env.render=false algo.image_branch=false \\
        train.max_frames=30000                                # grid-only, every algorithm (docs/results.md)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from time_to_solve import run_once  # noqa: E402

from pipeline.evaluation.reports import fmt  # noqa: E402

ALGOS = ("dqn", "ddqn", "eddqn", "drqn100", "drqn1000")


def mean_ci(values: list[float]) -> str:
    """'mean ± half-width' of a 95 % Student-t interval ('mean' alone for one value; the tables' own `fmt`)."""
    return fmt([v for v in values if v is not None], 2)


def row(algo: str, summaries: list[dict]) -> str:
    reached = sum(bool(s["reached_criterion"]) for s in summaries)
    frames = [s["env_steps_to_criterion"] for s in summaries if s["reached_criterion"]]
    evals = [s.get("evaluation") or {} for s in summaries]
    return " | ".join([
        algo, mean_ci([s["steps_avg"] for s in summaries]), mean_ci([s["completed"] for s in summaries]),
        mean_ci([s["reward_avg"] for s in summaries]), mean_ci([s["time_s"] for s in summaries]),
        f"{reached}/{len(summaries)}", mean_ci(frames), mean_ci([s["best_streak"] for s in summaries]),
        mean_ci([e.get("success_rate") for e in evals]), mean_ci([e.get("path_ratio") for e in evals]),
    ])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=20.0, help="wall-time cap per run")
    parser.add_argument("--seeds", type=lambda v: [int(x) for x in v.split(",")], default=[0, 1, 2])
    parser.add_argument("--algos", type=lambda v: v.split(","), default=list(ALGOS))
    parser.add_argument("--json", type=Path, default=None, help="also write every run's summary here")
    parser.add_argument("overrides", nargs="*", help="hydra overrides for every run")
    args = parser.parse_args()
    results = {algo: [run_once(seed, args.minutes, [f"algo={algo}", *args.overrides]) for seed in args.seeds]
               for algo in args.algos}
    if args.json:
        args.json.write_text(json.dumps(results, indent=1, default=str))
    print(f"\nseeds {args.seeds}; overrides: {' '.join(args.overrides) or 'none'}")
    print("| algo | steps avg | completed | reward avg | time (s) | reached | env steps to criterion | best streak "
          "| eval success | path ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for algo, summaries in results.items():
        print(f"| {row(algo, summaries)} |")


if __name__ == "__main__":
    main()
