"""Training in computer-vision mode (section "Learning Setting", Algorithm 1) as an explicit loop.

An explicit loop in the style of TorchRL's sota-implementations rather than `torchrl.trainers.Trainer`: the
paper's stopping rule (a success streak over episodes), per-episode metrics rows and resumable counters read
more plainly as ten lines of loop than as hooks registered at five points of a trainer.

    collect a batch (ε-greedy over valid moves, correction off) -> replay -> K updates (loss, Adam, hard copy
    every C) -> weights to the collector -> episodes, streak, metrics.csv, logger, checkpoint
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Sequence
from functools import partial

import torch
from tqdm import tqdm

from pipeline.training.agent import not_replayed
from pipeline.training.build import Training, build, epsilon, shares_network, sync_weights
from pipeline.training.checkpoint import TrainCheckpoint, TrainingDiverged
from pipeline.training.episodes import finished_episodes
from pipeline.training.loggers import log_batch
from pipeline.training.loop_state import LoopState
from pipeline.training.run_config import MainConfig, TrainSettings
from pipeline.training.summary import probe_image, write_summary
from pipeline.training.update_step import UpdateStep
from pipeline.training.weight_average import finish_with_average


def _save(checkpoint: TrainCheckpoint, state: LoopState, learner) -> None:
    state.target_counter = int(learner.target_updater.counter)
    carrier = checkpoint.components["trainer_state"]  # the dict the checkpoint writes as JSON
    carrier.clear()
    carrier.update(state.to_dict())
    checkpoint.save()


def train(config: MainConfig, overrides: Sequence[str] = ()) -> Training:
    """Run the loop until the success streak, the episode cap or the frame cap; then summary.json (the greedy
    evaluation on an unseen forest comes after, from pipeline.evaluation.greedy.evaluate_training).

    The run directory stays locked by this process until `Training.close` (or the process's end): the recipe
    still writes its evaluation, plots and mission into it. On an error the collector is shut down and the lock
    released."""
    t = build(config, overrides)
    try:
        _loop(t)
        if not t.checkpoint.exists():
            _save(t.checkpoint, t.state, t.agent.learner)
        write_summary(t)
    except BaseException:
        try:
            t.collector.shutdown()
        finally:
            t.close()
        raise
    return t


def _finished(settings: TrainSettings, state: LoopState) -> bool:
    """The paper's criterion (once `train.min_frames` have been collected), or a cap."""
    s, tracker = settings, state.tracker
    return ((tracker.solved and state.frames >= s.min_frames) or tracker.episodes >= s.max_episodes
            or (s.max_frames is not None and state.frames >= s.max_frames)
            or (s.max_minutes is not None and state.wall_time >= 60 * s.max_minutes))


def frames_to_go(settings: TrainSettings, state: LoopState, steps_per_episode: float) -> int:
    """The env steps the loop is expected to collect still: on to `train.min_frames`, then the rest of a streak of
    `success_streak` at the recent episode length (a streak under way is taken to go on), never past the episode or
    frame cap. The progress bar's total, so that its ETA is the run's, not the 1 500-episode cap's."""
    s, tracker = settings, state.tracker
    streak_left = max(s.success_streak - tracker.streak, 0) * steps_per_episode
    to_go = max(s.min_frames - state.frames, 0) + streak_left
    caps = [max(s.max_episodes - tracker.episodes, 0) * steps_per_episode]
    if s.max_frames is not None:
        caps.append(max(s.max_frames - state.frames, 0))
    return int(min(to_go, *caps))


def _loop(t: Training) -> None:
    """Collect a batch, extend the replay, learn, record the finished episodes, log, checkpoint; until `_finished`.

    The one place that sees the whole `Training`: each step below is handed only the pieces it uses."""
    s, state, agent = t.config.train, t.state, t.agent
    if t.config.run.progress:
        print(f"learner: {agent.algo} updates in {agent.learner.precision} on {t.device.type} "
              f"(learner.precision={agent.learner_cfg.precision}); network {t.config.algo.network()}", flush=True)
    # The last episodes' lengths, for the bar's estimate of what is left (a fresh run starts at the step limit).
    recent_steps: deque[int] = deque([agent.env_factory.env.max_steps], maxlen=s.success_streak)
    progress = tqdm(total=state.frames + frames_to_go(s, state, recent_steps[0]), initial=state.frames,
                    desc=f"train {agent.algo}", unit="frame", disable=not t.config.run.progress, dynamic_ncols=True)
    started = time.perf_counter() - state.wall_time
    update = agent.update_step()
    sync = partial(sync_weights, t.collector, agent.q_net, shares_network(t.device, t.config.collector["kind"]))
    skipped = not_replayed(agent.q_net)
    # Branch I's probe needs the replayed frames; without them there is nothing to probe.
    probe = None if "image" in skipped else partial(probe_image, agent.q_net)
    tick = time.perf_counter()
    # A resume of a finished run collects nothing.
    iterator = iter(t.collector) if not _finished(s, state) else iter(())
    for batch in iterator:
        # collect
        state.collect_time += time.perf_counter() - tick
        frames_before = state.frames
        state.frames += batch.numel()
        state.batches += 1
        # extend
        agent.replay.extend(batch.exclude(*skipped).reshape(-1))
        # update
        tick = time.perf_counter()
        learned = _learn(update, s, state, t.policy, sync=sync, probe=probe, checkpoint_path=t.checkpoint.path)
        state.learn_time += time.perf_counter() - tick
        state.q_mean = float(batch["chosen_action_value"].float().mean())
        # log (one ε for the rows, the bar and the logger: it anneals only as the collector acts)
        eps = epsilon(t.policy)
        rows = _record_episodes(batch, frames_before, learned, started, state, eps)
        t.run.append_metrics(rows)
        recent_steps.extend(int(r["steps"]) for r in rows)
        progress.total = state.frames + frames_to_go(s, state, sum(recent_steps) / len(recent_steps))
        progress.update(state.frames - progress.n)
        progress.set_postfix(ep=state.tracker.episodes, streak=state.tracker.streak, eps=f"{eps:.2f}",
                             loss=f"{state.loss:.4f}" if state.loss is not None else "-")
        log_batch(t.logger, batch, rows, state, eps=eps, lr=agent.learner_cfg.lr_at(state.frames),
                   log_images_every=s.log_images_every)
        state.wall_time = time.perf_counter() - started
        # checkpoint
        finished = _finished(s, state)
        if (finished and agent.weight_average is not None
                and finish_with_average(agent.weight_average, agent.q_net, agent.learner)):
            sync()  # the evaluation acts with the average too
        if finished or state.batches % s.checkpoint_every == 0:
            _save(t.checkpoint, state, agent.learner)
        if finished:
            break
        tick = time.perf_counter()
    progress.close()
    t.collector.shutdown()
    state.wall_time = time.perf_counter() - started


def _learn(update: UpdateStep, settings: TrainSettings, state: LoopState, policy: torch.nn.Module, *, sync,
           probe, checkpoint_path) -> int:
    """`train.updates_per_batch` updates once the replay is warm, the collector's weights (`sync`), branch I's
    `probe` (the first batch that learns, then every `image_probe_every`; None without branch I); the loss checked
    finite. Returns the updates made."""
    s = settings
    losses = []
    if update.ready(s.warmup_frames):
        losses, samples = update(state.frames, s.updates_per_batch)
        state.updates += len(losses)
        sync()
        if (s.image_probe_every and probe is not None
                and (state.image_effect is None or state.batches % s.image_probe_every == 0)):
            state.image_effect = probe(samples)
    policy.eval()  # act without dropout (the loss switches modes for its own passes)
    if losses:
        state.loss = sum(losses) / len(losses)
        if not math.isfinite(state.loss):
            raise TrainingDiverged(f"training diverged: the loss became {state.loss} at update "
                                   f"{state.updates}; the last good checkpoint in {checkpoint_path} was kept")
    return len(losses)


def _record_episodes(batch, frames_before: int, learned: int, started: float, state: LoopState,
                     eps: float) -> list[dict]:
    """The batch's finished decision-map episodes into the tracker (the 50-streak criterion): metrics.csv's rows."""
    rows, tracker = [], state.tracker
    probe = state.image_effect or {}
    width = batch.shape[0] if batch.ndim > 1 else 1
    for ep in finished_episodes(batch):
        tracker.record(ep)
        if tracker.solved and state.solved_at_frames is None:
            state.solved_at_frames = frames_before + (ep.t + 1) * width
            state.solved_at_updates = state.updates - learned
        rows.append(dict(episode=tracker.episodes, frames=frames_before + (ep.t + 1) * width,
                         updates=state.updates, steps=ep.steps, reward=round(ep.reward, 6),
                         success=int(ep.success), streak=tracker.streak, loss=state.loss,
                         q_mean=round(state.q_mean, 6), epsilon=eps,
                         image_zero=probe.get("zero_share"), image_dq=probe.get("dq_over_spread"),
                         image_flip=probe.get("action_changed"), wall_time=round(time.perf_counter() - started, 3)))
    return rows


__all__ = ["TrainingDiverged", "frames_to_go", "train"]
