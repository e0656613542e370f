"""What a mission's rules for a failed decision map buy: one trained model flown under each (loop_limit,
retarget_failed) pair, as recipes/mission.py flies it (multirotor, learning online, ε = 0.05, correction on).

Each pair starts from the same checkpoint, so every decision map before the first cut is flown move for move the
same. Prints per pair: success, decision maps, steps, SPL, and each map's steps against its optimum (BFS over the
true grid inside m̂ ∩ T_sa from where the map began), an `x` marking a map that failed.

    python benchmarks/mission_rules.py runs/<run>                               # F100: the paper's rule vs 2, 3, 4
    python benchmarks/mission_rules.py runs/<run> --mission F400 --rules none:0,3:0,3:1
    python benchmarks/mission_rules.py runs/<run> --rules 3:1 --seeds 0,1,2,3,4   # the spread over ε-draws
    python benchmarks/mission_rules.py runs/<run> --rules 3:1 --route-memory mission  # m̂ drawing the whole route
    python benchmarks/mission_rules.py runs/<run> --rules 3:1 --world-seed 1000  # the same mission in another forest

Steps and SPL are the figures; wall times only mean something on a quiet machine.
"""

from __future__ import annotations

import argparse
import time

from envs.navigation import ROUTE_MEMORIES
from pipeline.evaluation.mission import mission_spec
from pipeline.evaluation.protocol import fly
from pipeline.training.agent import load_agent


def parse_rules(text: str) -> list[tuple[int | None, bool]]:
    """`none:0,3:1` -> [(None, False), (3, True)]: loop_limit (or none) and retarget_failed (0 or 1)."""
    rules = []
    for item in text.split(","):
        limit, _, retarget = item.partition(":")
        if retarget not in ("0", "1") or not (limit == "none" or limit.isdigit() and int(limit) >= 1):
            raise ValueError(f"a rule is <loop_limit|none>:<0|1>, e.g. 3:1; got {item!r}")
        rules.append((None if limit == "none" else int(limit), retarget == "1"))
    return rules


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", help="a training run directory, or a mission directory")
    parser.add_argument("--mission", default="F100", help="the mission to fly (F100, F400, ...)")
    parser.add_argument("--mode", default="multirotor", choices=["multirotor", "computer_vision"])
    parser.add_argument("--rules", type=parse_rules, default=parse_rules("none:0,2:1,3:1,4:1"),
                        help="comma-separated <loop_limit|none>:<retarget 0|1> pairs")
    parser.add_argument("--max-decision-maps", type=int, default=400)
    parser.add_argument("--seeds", default="0", help="comma-separated mission seeds (the ε-draws; the route's "
                        "start and goal are the world's)")
    parser.add_argument("--no-learn", action="store_true", help="fly without learning online (the paper learns)")
    parser.add_argument("--epsilon", type=float, default=None, help="the mission's ε (default: the run's "
                        "learner.epsilon_mission, the paper's 0.05)")
    parser.add_argument("--route-memory", default=None, choices=ROUTE_MEMORIES,
                        help="the route m̂ shows (default: the run's env.route_memory)")
    parser.add_argument("--world-seed", type=int, default=None,
                        help="fly in this forest (env.seed) instead of the run's own (its training world)")
    args = parser.parse_args()
    spec = mission_spec(args.mission)
    seeds = [int(s) for s in args.seeds.split(",")]
    for (loop_limit, retarget), seed in ((rule, seed) for rule in args.rules for seed in seeds):
        _, agent = load_agent(args.checkpoint)  # afresh: the flight before learned online
        if args.world_seed is not None:
            agent.env_factory = agent.env_factory.with_env(seed=args.world_seed)
        started = time.perf_counter()
        r = fly(agent, spec, mode=args.mode, seed=seed, learn=not args.no_learn,
                max_decision_maps=args.max_decision_maps, loop_limit=loop_limit, retarget_failed=retarget,
                epsilon=args.epsilon, route_memory=args.route_memory)
        print(f"{spec.name} seed {seed} loop_limit={loop_limit} retarget_failed={retarget}: "
              f"{'success' if r.success else 'failed'}, {r.decision_maps} maps, {r.steps} steps, SPL {r.spl:.3f}, "
              f"wall {time.perf_counter() - started:.0f} s\n"
              f"  steps/optimum per map ({r.failed_maps} failed, x): {r.per_map_text()}", flush=True)


if __name__ == "__main__":
    main()
