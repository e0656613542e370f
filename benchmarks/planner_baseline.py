"""What the agent's sensing allows: the free-space planner (modules/free_space_planner.py) on the main job's env.

The planner sees exactly the decision map the Q-network's map branch sees and plans a shortest path over it,
taking every cell not known to be blocked as free. Prints, for the same protocol the trained models are measured
with:

1. the greedy evaluation: 200 decision maps of the unseen forest (seed 1000): success, steps / BFS optimum over
   the true grid, path ratio;
2. missions (default F100 and F400, multirotor, the missions' rules `loop_limit=3 retarget_failed=true`): steps,
   SPL, each decision map's steps against its optimum, and the SPL a policy that took every map's optimum would
   score on the same chain of maps (shortest path / Σ per-map optima).

    python benchmarks/planner_baseline.py
    python benchmarks/planner_baseline.py --missions F100 --mode computer_vision env.seed=1
    python benchmarks/planner_baseline.py --episodes 0 --missions F100 --epsilon 0.05 --seeds 0,1,2,3,4
    python benchmarks/planner_baseline.py --missions "" --near-goal-starts 1   # a mission's last maps (ĝ in m̂)

Trailing arguments are overrides of recipes/config/eddqn_forest.yaml (the env the planner runs in). Steps and
SPL are the figures: the planner alone has no randomness, so a run repeats move for move; `--epsilon` adds the
missions' random valid moves (drawn from torch's generator, seeded per mission seed).
"""

from __future__ import annotations

import argparse

import torch
from tensordict.nn import TensorDictSequential
from torchrl.data import Categorical

from modules.exploration import ValidEGreedyModule
from modules.free_space_planner import FreeSpacePlanner
from modules.q_network import NUM_ACTIONS
from pipeline.evaluation.greedy import evaluate_greedy
from pipeline.evaluation.mission import mission_spec, run_mission
from pipeline.training.agent import agent_config, env_factory
from pipeline.training.run_config import compose_main


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200, help="decision maps of the greedy evaluation")
    parser.add_argument("--world-seed", type=int, default=1000, help="the evaluation's unseen forest")
    parser.add_argument("--near-goal-starts", type=float, default=0.0, help="the evaluation's fraction of maps "
                        "that start within 4 cells of ĝ (1.0: a mission's last maps only)")
    parser.add_argument("--min-detour", type=int, default=0, help="the evaluation's maps: optimum >= Manhattan + "
                        "this (0: all maps)")
    parser.add_argument("--missions", default="F100,F400", help="comma-separated missions ('' for none)")
    parser.add_argument("--mode", default="multirotor", choices=["multirotor", "computer_vision"])
    parser.add_argument("--loop-limit", type=int, default=3, help="the missions' loop cut (0: none, the paper's)")
    parser.add_argument("--no-retarget", action="store_true", help="the paper's rule: a failed T_cell comes back")
    parser.add_argument("--max-decision-maps", type=int, default=400)
    parser.add_argument("--epsilon", type=float, default=0.0, help="missions only: a random valid move with this "
                        "probability (the trained models fly with the paper's 0.05); 0: the planner alone")
    parser.add_argument("--seeds", default="0", help="comma-separated mission seeds (the ε-draws)")
    parser.add_argument("overrides", nargs="*", help="config overrides, e.g. env.seed=1")
    args = parser.parse_args()
    factory = env_factory(agent_config(compose_main(["env.render=false", *args.overrides])))
    planner = FreeSpacePlanner()

    if args.episodes:
        e = evaluate_greedy(factory, None, world_seed=args.world_seed, episodes=args.episodes, policy=planner,
                            near_goal_starts=args.near_goal_starts, min_detour=args.min_detour)
        print(f"greedy evaluation, forest seed {e.world_seed}, {e.episodes} maps: success {e.success_rate:.1%}, "
              f"steps {e.steps_mean:.2f} / optimum {e.optimal_steps_mean:.2f}, path ratio {e.path_ratio:.3f}",
              flush=True)
    # The models' missions draw ε among the valid moves (modules.make_policy); the same module on the planner.
    policy = planner if args.epsilon == 0 else TensorDictSequential(
        planner, ValidEGreedyModule(Categorical(NUM_ACTIONS), args.epsilon)).eval()
    seeds = [int(s) for s in args.seeds.split(",")]
    for name, seed in ((name, seed) for name in filter(None, args.missions.split(",")) for seed in seeds):
        spec = mission_spec(name)
        mission_env = factory.with_env(mode=args.mode, domain=spec.domain, weather=spec.weather)
        torch.manual_seed(seed)  # the ε-draws, as pipeline.evaluation.protocol.fly seeds them
        r = run_mission(mission_env, policy, distance=spec.distance, max_decision_maps=args.max_decision_maps,
                        seed=seed, loop_limit=args.loop_limit or None, retarget_failed=not args.no_retarget)
        optima = [o for o in r.optimal_steps_per_map if o is not None]
        ceiling = r.shortest_path / sum(optima) if optima and len(optima) == len(r.steps_per_map) else None
        print(f"{spec.name} ({args.mode}, seed {seed}, ε {args.epsilon:g}): {'success' if r.success else 'failed'}, "
              f"{r.decision_maps} maps, "
              f"{r.steps} steps, shortest path {r.shortest_path:.0f}, SPL {r.spl:.3f}; Σ per-map optima "
              f"{sum(optima)}" + ("" if ceiling is None else f" (SPL of taking each optimum {min(ceiling, 1):.3f})")
              + f"\n  steps/optimum per map ({r.failed_maps} failed, x): {r.per_map_text()}", flush=True)


if __name__ == "__main__":
    main()
