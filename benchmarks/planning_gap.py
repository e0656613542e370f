"""The gap between a trained model and the planner that learns nothing, on the same flights.

For each run: F100 and F400 (computer-vision mode by default, the missions' rules, the model frozen, ε = the run's
`learner.epsilon_mission`, 0.05) over several mission seeds (the ε-draws), flown by

- **model**: the trained network with its camera;
- **grey frame**: the same network with a mid-grey frame in place of every camera frame (runs with branch I);
- **planner**: `modules/free_space_planner.py` (BFS over m̂'s cells not known to be blocked) under the same ε,
  with the map as the run senses it (`env.sense_ahead=0`) and with the wedge oracle (`env.sense_ahead=5`: every
  obstacle of the camera's view wedge up to 5 cells ahead recorded on arrival, what a perfect camera could tell),
  and with only the wedge's cells in the line of sight recorded (`env.sense_ahead_in_sight`: a perfect camera that
  remembers what it saw);
- **planner, camera map** (runs with `algo.camera_map`): the same planner over m̂ and what the model's occupancy
  head predicts from each frame (`CameraMapPlanner`, the run's `camera_detour` rule): what the head's predictions
  are worth to a policy that plans over them without error, between the sensed map and the oracle;
- **planner, camera map p≥t, reach k** (`--head-rules 0.5/3,0.85/5`, runs with `algo.camera_map`): the same over the
  head's predictions taken as blocked at probability ≥ t and only up to k cells ahead: which of the head's
  predictions pay (the run's own rule is its `camera_reach` at 0.5);
- **planner, camera r/f** (`--cameras 0.6/0.05,0.8/0.02`): the same planner over a camera of chosen quality, the
  env's visible-cell labels each reported at recall r (blocked cells) and false-positive rate f (free cells), at the
  run's `camera_detour` (4 where the run has none): what quality of camera the missions need;
- **planner, camera r/f in M** (`--memory-cameras 0.6/0.02,...`): a camera of that quality that writes what it sees
  into M and keeps it (`env.sense_ahead=5 env.sense_ahead_in_sight=true env.sense_ahead_noise=[r,f]`).

Prints each flight's SPL, the means, and model ÷ planner with the sensing the run was trained with. Planner
flights depend only on the env, so runs of one env share them.

    python benchmarks/planning_gap.py runs/<run> [runs/<run2> ...]
    python benchmarks/planning_gap.py runs/<run> --missions F100 --seeds 0,1,2,3,4,5,6,7,8,9 --json gap.json
    python benchmarks/planning_gap.py runs/<run> --cameras 0.5/0.05,0.8/0.02,1/0 --no-model

SPL and steps are the figures (no timing): they do not depend on the CPU.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np
import torch
from tensordict.nn import TensorDictModule, TensorDictSequential
from torchrl.data import Categorical

from modules import NetworkConfig, make_policy
from modules.exploration import ValidEGreedyModule
from modules.free_space_planner import CameraMapPlanner, FreeSpacePlanner, head_wedge, noisy_labels
from modules.q_network import NUM_ACTIONS, encoder_of
from pipeline.evaluation.mission import mission_spec, run_mission
from pipeline.training.agent import load_agent

ORACLE = 5  # env.sense_ahead of the planner's second row: the whole wedge m̂ shows ahead
CAMERA_DETOUR = NetworkConfig().camera_detour  # the noisy cameras' detour where the run has no camera map


def fly(factory, policy, mission: str, mode: str, seed: int, max_maps: int) -> dict:
    """One mission flown by `policy` as `pipeline.evaluation.protocol.fly` flies a frozen model (same ε seeding)."""
    spec = mission_spec(mission)
    env = factory.with_env(mode=mode, domain=spec.domain, weather=spec.weather)
    torch.manual_seed(seed)
    r = run_mission(env, policy, distance=spec.distance, max_decision_maps=max_maps, seed=seed)
    return {"success": r.success, "steps": r.steps, "spl": r.spl, "spl_path": r.spl_path, "failed_maps": r.failed_maps,
            "blocked": len(r.blocked)}


def rows_for(run: str, args, planner_cache: dict) -> tuple[dict[str, dict[str, list[dict]]], int]:
    """Every row's flights for `run`, and the `env.sense_ahead` it was trained with."""
    _, agent = load_agent(run, components=("loss",))  # frozen flights: the networks, not the replay
    eps = agent.learner_cfg.epsilon_mission if args.epsilon is None else args.epsilon
    policy = make_policy(agent.q_net, epsilon=eps, correction=True, greedy_masked=agent.learner_cfg.greedy_masked,
                         action_spec=agent.action_spec)
    policies = {} if args.no_model else {"model": policy}
    if "image" in agent.q_net.in_keys and not args.no_model:
        grey = TensorDictModule(torch.zeros_like, in_keys=["image"], out_keys=["image"])  # 0: mid-grey in [-1, 1]
        policies["grey frame"] = TensorDictSequential(grey, policy)
    planner = TensorDictSequential(FreeSpacePlanner(), ValidEGreedyModule(Categorical(NUM_ACTIONS), eps)).eval()
    encoder = encoder_of(agent.q_net)
    detour = encoder.network.camera_detour if encoder is not None else CAMERA_DETOUR
    if encoder is not None and encoder.ahead_head is not None:
        camera = CameraMapPlanner(head_wedge(encoder), "image", camera_detour=detour,
                                  camera_reach=encoder.network.camera_reach, sensed_free=encoder.network.sensed_free)
        policies["planner, camera map"] = TensorDictSequential(
            camera, ValidEGreedyModule(Categorical(NUM_ACTIONS), eps)).eval()
        for threshold, reach in args.head_rules:
            rule = CameraMapPlanner(thresholded(head_wedge(encoder), threshold), "image", camera_detour=detour,
                                    camera_reach=int(reach), sensed_free=encoder.network.sensed_free)
            policies[f"planner, camera map p≥{threshold:g}, reach {int(reach)}"] = TensorDictSequential(
                rule, ValidEGreedyModule(Categorical(NUM_ACTIONS), eps)).eval()
    rows: dict[str, dict[str, list[dict]]] = {}
    for name, p in policies.items():
        rows[name] = {m: [fly(agent.env_factory, p, m, args.mode, s, args.max_decision_maps) for s in args.seeds]
                      for m in args.missions}
    env = agent.env_factory.env
    for sense, in_sight in ((0, False), (ORACLE, False), (ORACLE, True)):
        # The planner reads m̂ alone: its flights are the same without rendering, and far cheaper.
        sensing = dict(sense_ahead=sense, sense_ahead_in_sight=in_sight, render=False)
        key = (dataclasses.replace(env, **sensing), eps, args.mode)
        if key not in planner_cache:
            factory = agent.env_factory.with_env(**sensing)
            planner_cache[key] = {m: [fly(factory, planner, m, args.mode, s, args.max_decision_maps)
                                      for s in args.seeds] for m in args.missions}
        rows[f"planner, sense_ahead={sense}" + (", in sight" if in_sight else "")] = planner_cache[key]
    labelled = agent.env_factory.with_env(occupancy_labels=True, render=False)  # labels from the world, no frames
    for recall, false_positive in args.memory_cameras:
        writes_m = agent.env_factory.with_env(sense_ahead=ORACLE, sense_ahead_in_sight=True,
                                              sense_ahead_noise=(recall, false_positive), render=False)
        rows[f"planner, camera {recall:g}/{false_positive:g} in M"] = {
            m: [fly(writes_m, planner, m, args.mode, s, args.max_decision_maps) for s in args.seeds]
            for m in args.missions}
    for recall, false_positive in args.cameras:
        camera = CameraMapPlanner(noisy_labels(recall, false_positive), "ahead_occupancy", camera_detour=detour)
        noisy = TensorDictSequential(camera, ValidEGreedyModule(Categorical(NUM_ACTIONS), eps)).eval()
        rows[f"planner, camera {recall:g}/{false_positive:g}"] = {
            m: [fly(labelled, noisy, m, args.mode, s, args.max_decision_maps) for s in args.seeds]
            for m in args.missions}
    return rows, agent.env_factory.env.sense_ahead


def thresholded(wedge, threshold: float):
    """``wedge``'s predictions as blocked (1) where P(blocked) ≥ ``threshold``, else free (0)."""
    return lambda frames: (wedge(frames) >= threshold).float()


def float_pairs(value: str) -> list[tuple[float, ...]]:
    """``"0.6/0.02,0.8/0.01"`` → ``[(0.6, 0.02), (0.8, 0.01)]``: the pair options' format."""
    return [tuple(float(x) for x in pair.split("/")) for pair in value.split(",")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="training run directories (or mission directories)")
    parser.add_argument("--missions", type=lambda v: v.split(","), default=["F100", "F400"])
    parser.add_argument("--seeds", type=lambda v: [int(s) for s in v.split(",")], default=[0, 1, 2, 3, 4])
    parser.add_argument("--mode", default="computer_vision", choices=["computer_vision", "multirotor"])
    parser.add_argument("--epsilon", type=float, default=None, help="default: the run's learner.epsilon_mission")
    parser.add_argument("--max-decision-maps", type=int, default=400)
    parser.add_argument("--json", default=None, help="write every flight here")
    parser.add_argument("--cameras", default=[], help="planner rows over noisy cameras, recall/false-positive pairs",
                        type=float_pairs)
    parser.add_argument("--memory-cameras", default=[], help="planner rows over noisy cameras that write M, r/f pairs",
                        type=float_pairs)
    parser.add_argument("--head-rules", default=[], help="planner rows over the run's head, threshold/reach pairs",
                        type=float_pairs)
    parser.add_argument("--no-model", action="store_true", help="fly the planners only")
    args = parser.parse_args()
    cache: dict = {}
    everything = {}
    for run in args.runs:
        rows, sense_ahead = rows_for(run, args, cache)
        everything[run] = rows
        own = f"planner, sense_ahead={ORACLE if sense_ahead else 0}"
        print(f"\n{run} (trained with env.sense_ahead={sense_ahead}), "
              f"{args.mode}, seeds {','.join(map(str, args.seeds))}")
        for name, by_mission in rows.items():
            cells = []
            for m, flights in by_mission.items():
                spl = [f["spl"] for f in flights]
                done = sum(f["success"] for f in flights)
                cells.append(f"{m} {np.mean(spl):.3f} ({done}/{len(flights)}: "
                             + " ".join(f"{v:.2f}" for v in spl) + ")")
            print(f"  {name:<24} " + " | ".join(cells), flush=True)
        for m in args.missions if "model" in rows else ():
            model = np.mean([f["spl"] for f in rows["model"][m]])
            plan = np.mean([f["spl"] for f in rows[own][m]])
            grey = (f", grey − model {np.mean([f['spl'] for f in rows['grey frame'][m]]) - model:+.3f}"
                    if "grey frame" in rows else "")
            print(f"  {m}: model ÷ {own} {model / plan:.3f}{grey}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(everything, indent=1) + "\n")


if __name__ == "__main__":
    main()
