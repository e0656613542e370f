"""How well the camera writes the map: precision and recall of `algo.camera_map`'s occupancy prediction per distance
ahead, on an unseen forest, in clear weather and in each weather given.

The trained model flies decision maps from random starts (ε = 0.05, its own policy) in the forest `--world-seed`
for `--steps` steps per weather; at every state its occupancy head predicts the camera wedge's cells (1–5 cells
ahead, 90°) and the env's `ahead_occupancy` says what the world holds there (occlusion ignored, as
`env.sense_ahead` records it). A cell counts as predicted blocked at probability >= 0.5 (what the in-network
distances take as blocked). Prints per weather and distance: labelled cells, the share blocked, precision, recall.

    python benchmarks/camera_map.py runs/<run>
    python benchmarks/camera_map.py runs/<run> --weather none,fog15,fog30,fog50,snow30,dust30 --steps 3000
    python benchmarks/camera_map.py runs/<run> --weather none --mode multirotor   # the flying UAV's frames

Counts, not times: the figures do not depend on the CPU.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from envs.config import MODES
from modules import make_policy
from modules.q_network import AHEAD, PREDICTED_BLOCKED, encoder_of
from pipeline.training.agent import load_agent


def occupancy_scores(agent, weather: str, world_seed: int, steps: int, seed: int,
                     mode: str = "computer_vision") -> list[dict]:
    """Per distance ahead (1..5): labelled cells, blocked share, precision and recall of the prediction."""
    encoder = encoder_of(agent.q_net)
    if encoder is None or encoder.ahead_head is None:
        raise ValueError("this run's network has no occupancy head (trained without algo.camera_map)")
    env = agent.env_factory.with_env(seed=world_seed, weather=weather, mode=mode)()
    env.set_seed(seed)
    torch.manual_seed(seed)
    policy = make_policy(agent.q_net, epsilon=0.05, greedy_masked=agent.learner_cfg.greedy_masked,
                         action_spec=agent.action_spec)
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        rollout = env.rollout(steps, policy, break_when_any_done=False)
        _, hidden = encoder.image_branch(rollout["image"], with_hidden=True, hidden=encoder.camera_head)
        blocked = torch.sigmoid(encoder.ahead_head(hidden)).view(-1, *rollout["ahead_occupancy"].shape[1:])
    env.close()
    labels = rollout["ahead_occupancy"]
    rows = []
    for k in range(AHEAD):
        known = labels[:, k] >= 0
        truth = labels[:, k][known] > 0.5
        said = blocked[:, k][known] >= PREDICTED_BLOCKED
        tp = int((truth & said).sum())
        rows.append({"ahead": k + 1, "cells": int(known.sum()), "blocked_share": float(truth.float().mean()),
                     "precision": tp / max(int(said.sum()), 1), "recall": tp / max(int(truth.sum()), 1)})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", help="a training run directory (or a mission directory)")
    parser.add_argument("--world-seed", type=int, default=1000, help="the unseen forest (the greedy evaluation's)")
    parser.add_argument("--weather", default="none,fog15,fog30,fog50", help="comma-separated weathers")
    parser.add_argument("--steps", type=int, default=2000, help="states per weather")
    parser.add_argument("--seed", type=int, default=0, help="starts and ε-draws (the same for every weather)")
    parser.add_argument("--mode", default="computer_vision", choices=MODES,
                        help="the sim mode the frames come from (multirotor: the onboard camera of the flying UAV)")
    parser.add_argument("--json", default=None, help="write the figures here")
    args = parser.parse_args()
    _, agent = load_agent(args.run, components=("loss",))  # the networks alone: an image run's replay is ~1 GB
    results = {}
    print(f"{args.run}: forest {args.world_seed}, {args.mode}, {args.steps} states per weather; precision / recall at "
          f"p >= {PREDICTED_BLOCKED}")
    for weather in args.weather.split(","):
        rows = occupancy_scores(agent, weather, args.world_seed, args.steps, args.seed, args.mode)
        results[weather] = rows
        print(f"  {weather:<7} " + " | ".join(
            f"{r['ahead']} ahead: {r['precision']:.2f} / {r['recall']:.2f} ({r['blocked_share']:.0%} of "
            f"{r['cells']})" for r in rows), flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()
