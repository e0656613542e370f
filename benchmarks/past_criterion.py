"""What training past the criterion buys: train in stages of env steps (never stopping at 50 in a row), and after
each stage measure the greedy policy on an unseen forest and fly missions without online learning.

Each stage resumes the run of the previous one (the same run, continued), so the stages are one training curve.
After each: the greedy evaluation of summary.json (ε = 0, 200 decision maps of forest seed 1000) and, per
mission, the success, steps and SPL of a computer-vision flight with ε = 0 and no online learning, with the
steps each decision map took against its optimum (BFS over the true grid inside m̂ ∩ T_sa from where the map
began) so that a mission's excess over the shortest path can be put on the maps that cost it.

    python benchmarks/past_criterion.py --seeds 0 --stages 20000,30000,40000 env.render=false algo.image_branch=false
    python benchmarks/past_criterion.py --seeds 1 --stages 20000,30000 --missions F100     # with images

Frames are the figure here; wall times are printed but only mean something on a quiet machine.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from modules import make_policy
from pipeline.evaluation.mission import MissionReport, mission_spec, run_mission
from pipeline.training.agent import Agent, load_agent
from pipeline.training.run_config import compose_main
from pipeline.training.train import train


def greedy_mission(agent: Agent, name: str, max_decision_maps: int) -> MissionReport:
    """A computer-vision flight of mission `name` with the greedy policy (ε = 0, masked as in training), no
    correction and no online learning."""
    spec = mission_spec(name)
    policy = make_policy(agent.q_net, epsilon=0.0, correction=False, greedy_masked=agent.learner_cfg.greedy_masked,
                         action_spec=agent.action_spec)
    factory = agent.env_factory.with_env(mode="computer_vision", domain=spec.domain, weather=spec.weather)
    return run_mission(factory, policy, distance=spec.distance, max_decision_maps=max_decision_maps, seed=0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0", help="comma-separated training seeds")
    parser.add_argument("--stages", default="20000,30000,40000", help="comma-separated env-step totals")
    parser.add_argument("--missions", default="F100,F400", help="comma-separated missions after each stage")
    parser.add_argument("--max-decision-maps", type=int, default=120)
    parser.add_argument("--per-map", action="store_true", help="print each decision map's steps/optimum")
    parser.add_argument("overrides", nargs="*", help="hydra overrides of recipes/config/eddqn_forest.yaml")
    args = parser.parse_args()
    for seed in (int(s) for s in args.seeds.split(",")):
        run = Path(tempfile.mkdtemp(prefix=f"past-criterion-{seed}-")) / "run"
        for i, frames in enumerate(int(s) for s in args.stages.split(",")):
            if i == 0:
                t = train(compose_main([
                    "logger=none", "run.progress=false", f"seed={seed}", f"run.dir={run}",
                    "train.success_streak=1000000", "train.max_episodes=1000000", f"train.max_frames={frames}",
                    *args.overrides]))
            else:
                t = train(compose_main([f"resume={run}"]), [f"train.max_frames={frames}"])
            s, rows = t.run.read_summary(), t.run.read_metrics()
            t.close()  # the run directory's lock: the next stage resumes it
            first = next((int(r["frames"]) for r in rows if int(r["streak"]) >= 50), None)
            e = s["evaluation"]
            print(f"seed {seed} frames {s['env_steps']}: first 50 in a row at {first or '-'} frames, best streak "
                  f"{max(int(r['streak']) for r in rows)}, {s['time_s']:.0f} s; greedy eval {e['success_rate']:.1%}, "
                  f"path ratio {e['path_ratio'] or float('nan'):.2f}", flush=True)
            _, agent = load_agent(run)
            for name in filter(None, args.missions.split(",")):
                m = greedy_mission(agent, name, args.max_decision_maps)
                optima = sum(o or 0 for o in m.optimal_steps_per_map)
                print(f"  {name}: {'success' if m.success else 'failed'}, {m.decision_maps} maps, {m.steps} steps "
                      f"(sum of per-map optima {optima}, shortest {m.shortest_path:.0f}), SPL {m.spl:.2f}", flush=True)
                if args.per_map:
                    pairs = zip(m.steps_per_map, m.optimal_steps_per_map, strict=True)
                    print(f"    steps/optimum per map: {' '.join(f'{s}/{o}' for s, o in pairs)}", flush=True)
        print(f"run directory: {run}")


if __name__ == "__main__":
    main()
