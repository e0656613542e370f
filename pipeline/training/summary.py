"""summary.json of a training run: the paper's training-table columns (Table training_forest) over metrics.csv,
what it took to get there, and what branch I contributes to the decision at the end (modules/image_effect.py).
The greedy evaluation on an unseen forest adds its own key afterwards (pipeline.evaluation.greedy)."""

from __future__ import annotations

import warnings
from dataclasses import asdict
from typing import TYPE_CHECKING

import torch

from modules.image_effect import REPLACEMENTS, image_effect
from pipeline.training.agent import not_replayed
from pipeline.training.loop_state import LoopState
from pipeline.training.replay import as_sequences
from pipeline.training.run_config import TrainSettings

if TYPE_CHECKING:
    from pipeline.training.build import Training


def write_summary(t: Training) -> None:
    """After the loop: summary.json (Table training_forest's columns, branch I's effect).
    The final probe samples the replay before the greedy evaluation runs, as it always has, so that summary.json
    stays comparable with earlier runs'."""
    agent = t.agent
    summary = summarize(t.run.read_metrics(), t.state, t.config.train, algo=agent.algo, setting=t.config.setting,
                        precision=agent.learner.precision, seed=t.config.seed, env_config=asdict(agent.env_factory.env))
    summary["image_effect"] = final_image_effect(agent.q_net, agent.replay, not_replayed(agent.q_net),
                                                 agent.sequence_length, t.device)
    t.run.write_summary(summary)


def probe_image(q_net: torch.nn.Module, samples: list) -> dict:
    """Branch I's zeros and effect on the decision over this batch's replayed states (no draw of its own, so the
    run's numbers stay those of a run without the probe): metrics.csv's image_* columns and the logger."""
    return image_effect(q_net, torch.cat(samples)).to_dict()


FINAL_PROBE_STATES = 1024


def final_image_effect(q_net: torch.nn.Module, replay, not_replayed: tuple, sequence_length: int | None,
                       device: torch.device) -> dict | None:
    """summary.json "image_effect": the trained network over `FINAL_PROBE_STATES` replayed states (fewer when the
    replay holds fewer: more draws would only repeat them), each frame replaced by another state's (``foreign``) and
    by a blank one; None without branch I."""
    if "image" in not_replayed or len(replay) == 0:
        return None
    with warnings.catch_warnings():  # the replay's "conflicting batch_sizes" warning: the larger sample is meant
        warnings.simplefilter("ignore", UserWarning)
        states = as_sequences(replay.sample(min(FINAL_PROBE_STATES, len(replay))), sequence_length)
    effects = {r: image_effect(q_net, states.to(device), r) for r in REPLACEMENTS}
    return {r: e.to_dict() for r, e in effects.items() if e is not None} or None


def summarize(rows: list[dict], state: LoopState, settings: TrainSettings, *, algo: str, setting: str,
              precision: str, seed: int, env_config: dict) -> dict:
    """The paper's training-table columns (Table training_forest) over metrics.csv's `rows`, and what it took to
    get there."""
    tracker = state.tracker
    steps = [int(r["steps"]) for r in rows]
    rewards = [float(r["reward"]) for r in rows]
    return {
        "algo": algo,
        "setting": setting,
        "precision": precision,
        "seed": seed,
        "episodes": len(rows),
        "steps_avg": sum(steps) / len(steps) if steps else None,
        "completed": sum(int(r["success"]) for r in rows),
        "reward_avg": sum(rewards) / len(rewards) if rewards else None,
        "time_s": round(state.wall_time, 3),
        "env_steps": state.frames,
        "updates": state.updates,
        "reached_criterion": state.solved_at_frames is not None,  # at any point (train.min_frames goes on)
        "success_streak_target": settings.success_streak,
        "best_streak": tracker.best_streak,
        "env_steps_to_criterion": state.solved_at_frames,
        "updates_to_criterion": state.solved_at_updates,
        "collect_time_s": round(state.collect_time, 3),
        "learn_time_s": round(state.learn_time, 3),
        "env_config": env_config,
    }


__all__ = ["FINAL_PROBE_STATES", "final_image_effect", "probe_image", "summarize", "write_summary"]
