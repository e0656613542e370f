"""Hard decision maps: greedy policies on a mission's last maps and on detour maps, beside uniform starts.

Every mission ends with a decision map whose T_cell is ĝ, in the corner of T_sa, so two sides of m̂ lie outside
it. Uniform random starts (the paper's training) give that geometry to ~0.5 % of training episodes;
`env.near_goal_starts` gives it to a chosen fraction. This prints, per run directory, the greedy evaluation
(ε = 0, 200 decision maps of the unseen forest seed 1000, computer-vision mode) from uniform starts and from
starts within 4 cells of ĝ (`near_goal_starts=1`), and on detour maps (`--min-detour`, default 4: the BFS optimum
exceeds the Manhattan distance to T_cell by at least that many steps, the dead ends and pockets a mission loses
its steps in): success, steps / BFS optimum and path ratio. The free-space planner's figures on the same maps:
`python benchmarks/planner_baseline.py --missions "" --near-goal-starts 1` (or `--min-detour 4`).

    python benchmarks/final_maps.py runs/<run> [runs/<run> ...] [--episodes 200] [--world-seed 1000]
    python benchmarks/final_maps.py runs/<run> --blank-frames   # the same maps with the camera off (a grey frame)

Figures are success rates and step counts (deterministic per run and seed), not times.
"""

from __future__ import annotations

import argparse

import torch
from tensordict.nn import TensorDictModule, TensorDictSequential

from modules import make_policy
from pipeline.evaluation.greedy import evaluate_greedy
from pipeline.training.agent import load_agent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="training run directories (or mission directories)")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--world-seed", type=int, default=1000, help="the evaluation's unseen forest")
    parser.add_argument("--min-detour", type=int, default=4, help="detour maps: optimum >= Manhattan + this")
    parser.add_argument("--blank-frames", action="store_true", help="the policy sees a mid-grey frame instead of "
                        "the camera's: what branch I does for the decision")
    args = parser.parse_args()
    for run in args.runs:
        _, agent = load_agent(run)
        policy = None
        if args.blank_frames:
            policy = TensorDictSequential(
                TensorDictModule(torch.zeros_like, in_keys=["image"], out_keys=["image"]),
                make_policy(agent.q_net, epsilon=0.0, greedy_masked=agent.learner_cfg.greedy_masked))
            run = f"{run} (blank frames)"
        for label, fraction, detour in (("uniform starts", 0.0, 0), ("last maps (ĝ in m̂)", 1.0, 0),
                                        (f"detour maps (≥ {args.min_detour})", 0.0, args.min_detour)):
            e = evaluate_greedy(agent.env_factory, agent.q_net, world_seed=args.world_seed, episodes=args.episodes,
                                greedy_masked=agent.learner_cfg.greedy_masked, near_goal_starts=fraction,
                                min_detour=detour, policy=policy)
            ratio = "-" if e.path_ratio is None else f"{e.path_ratio:.2f}"
            print(f"{run}: {label}: success {e.success_rate:.1%}, steps {e.steps_mean:.2f} / optimum "
                  f"{e.optimal_steps_mean:.2f}, path ratio {ratio}", flush=True)


if __name__ == "__main__":
    main()
