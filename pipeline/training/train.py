"""Training in computer-vision mode (section "Learning Setting", Algorithm 1) as an explicit loop.

An explicit loop in the style of TorchRL's sota-implementations rather than `torchrl.trainers.Trainer`: the
paper's stopping rule (a success streak over episodes), per-episode metrics rows and resumable counters read
more plainly as ten lines of loop than as hooks registered at five points of a trainer.

    collect a batch (ε-greedy over valid moves, correction off) -> replay -> K updates (loss, Adam, hard copy
    every C) -> weights to the collector -> episodes, streak, metrics.csv, logger, checkpoint
"""

from __future__ import annotations

import copy
import math
import time
import uuid
import warnings
from collections import deque
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from functools import partial

import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from tensordict.nn import TensorDictSequential
from torchrl.checkpoint import GlobalRNGState
from torchrl.collectors import BaseCollector
from tqdm import tqdm

from envs.navigation import Outcome
from modules import make_policy
from modules.image_effect import REPLACEMENTS, image_effect
from pipeline.collection.collectors import check_collector, make_collector
from pipeline.training.agent import Agent, AgentConfig, agent_config, build_agent, not_replayed, saved_config
from pipeline.training.checkpoint import TrainCheckpoint, TrainingDiverged
from pipeline.training.env_replay import CollectorState
from pipeline.training.episodes import EpisodeTracker, finished_episodes
from pipeline.training.loggers import RunLogger
from pipeline.training.loop_state import LoopState
from pipeline.training.replay import as_sequences
from pipeline.training.run_config import MainConfig, RunSettings, TrainSettings, main_config, merged, to_yaml
from pipeline.training.run_dir import RunDirectory
from pipeline.training.update_step import UpdateStep, learner_device
from pipeline.training.weight_average import finish_with_average, make_weight_average


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        device = torch.device(name)
    except (RuntimeError, TypeError) as err:
        raise ValueError(f"device must be auto, cpu, cuda or cuda:N; got {name!r}") from err
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device={name!r} but no CUDA device is available; use device=auto or cpu")
    return device



@dataclass
class Training:
    """What the loop touches, built from one config (see `build`)."""

    config: MainConfig
    run: RunDirectory
    agent: Agent  # network, learner, replay, env factory, the acting copy and the weight average
    policy: TensorDictSequential  # the collector's ε-greedy policy over valid moves (modules.make_policy)
    collector: BaseCollector  # any of pipeline/collection/collectors.py's kinds
    logger: RunLogger
    checkpoint: TrainCheckpoint
    state: LoopState  # the loop's counters and episode tracker (pipeline/training/loop_state.py)

    @property
    def device(self) -> torch.device:
        return learner_device(self.agent.learner)

    def close(self) -> None:
        """Give up the run directory's lock once nothing more is written into it."""
        self.run.release()


def validate(config: MainConfig) -> AgentConfig:
    """Check what no single node can before anything is built or written (each node checked its fields when
    `main_config` built it): the device, the agent's nodes together, the collector, n-step replay against both."""
    resolve_device(config.device)
    agent = agent_config(config)
    col = config.collector
    if "kind" not in col:
        raise ValueError("collector.kind has no value: pick a collector (collector=single)")
    check_collector(col["kind"], col.get("workers"), col.get("frames_per_batch"), col)
    _check_n_steps(agent, col)
    return agent


def _check_n_steps(agent: AgentConfig, col: dict) -> None:
    """n-step transitions are summed over consecutive steps of one env: each replayed batch must be one."""
    n = agent.learner.n_steps
    if n == 1:
        return
    if agent.recurrent:
        raise ValueError(f"learner.n_steps={n} needs a feed-forward algo; {agent.algo} replays sequences (use 1)")
    if col["kind"] != "single":
        raise ValueError(f"learner.n_steps={n} needs collector=single (one env's consecutive steps per batch); "
                         f"got collector.kind={col['kind']}")
    if n >= col["frames_per_batch"]:
        raise ValueError(f"learner.n_steps={n} must be below collector.frames_per_batch ({col['frames_per_batch']})")


RESUMABLE_GROUPS = ("algo", "env", "collector", "logger")


def resumed_config(run: RunDirectory, overrides: Sequence[str] = ()) -> MainConfig:
    """The saved config of `run`, with dotted command-line overrides (e.g. `train.max_frames=500`) on top."""
    dotted = [o.lstrip("+") for o in overrides if not o.split("=", 1)[0].lstrip("+~").startswith("resume")]
    for item in dotted:
        key = item.split("=", 1)[0].lstrip("~")
        if key in RESUMABLE_GROUPS:
            raise ValueError(f"resume continues the saved config; {item!r} would switch a config group "
                             f"(only dotted overrides such as train.max_frames=500 may change on resume)")
    return main_config(merged(saved_config(run, typed=False), OmegaConf.from_dotlist(dotted),
                              {"resume": str(run.path)}))


def build(config: MainConfig, overrides: Sequence[str] = ()) -> Training:
    """Everything from one config; with `resume`, the run's saved config plus the dotted `overrides`.

    Nothing is written before the whole config has been checked; a new run directory, or the resumed one, is
    then locked by this process (pipeline/training/run_dir.py) until `Training.close` or the process ends."""
    resume = config.resume
    if resume:
        config = resumed_config(RunDirectory.existing(resume), overrides)
    agent_cfg = validate(config)
    if resume:
        run = RunDirectory.existing(resume, lock=True)
    else:
        run = RunDirectory.create(config.run.root, agent_cfg.algo, config.seed, config.run.dir)
    try:
        if not resume:
            run.write_config(to_yaml(config))
        return _build(config, run, agent_cfg, bool(resume))
    except BaseException:
        run.release()
        if not resume:
            run.discard_if_unused()
        raise


def _build(config: MainConfig, run: RunDirectory, agent_cfg: AgentConfig, resume: bool) -> Training:
    learner_cfg, col = agent_cfg.learner, config.collector
    torch.manual_seed(config.seed)
    device = resolve_device(config.device)
    agent = build_agent(config, device, agent_cfg)
    # Collection stays on the CPU; on a GPU box the policy is a CPU copy that receives the learner's weights.
    agent.acting_net = None if device.type == "cpu" else copy.deepcopy(agent.q_net).cpu()
    workers = col["workers"]
    # ε anneals in each worker over its share of the frames (modules/exploration.py).
    policy = make_policy(agent.actor, epsilon=learner_cfg.epsilon_train, correction=False,
                         action_spec=agent.action_spec, greedy_masked=learner_cfg.greedy_masked,
                         epsilon_start=learner_cfg.epsilon_start,
                         anneal_frames=-(-learner_cfg.epsilon_anneal_frames // max(workers, 1)),
                         epsilon_revisit=learner_cfg.epsilon_revisit, revisit_code=int(Outcome.REVISIT))
    collector = make_collector(col["kind"], agent.env_factory, policy, frames_per_batch=col["frames_per_batch"],
                               workers=workers, seed=config.seed, options=col)
    state = LoopState(tracker=EpisodeTracker(config.train.success_streak), logger_run_id=uuid.uuid4().hex[:16])
    single = col["kind"] == "single"
    extra = dict(trainer_state=state.to_dict(), rng=GlobalRNGState())  # the checkpoint's JSON carrier
    agent.weight_average = make_weight_average(agent.q_net, learner_cfg)
    if agent.weight_average is not None:
        extra["weight_average"] = agent.weight_average
    if single:  # the env, the episode in progress and the ε schedule: an exact resume (pipeline/training/env_replay.py)
        extra.update(collector=CollectorState(collector), explorer=explorer(policy))
    checkpoint = agent.checkpoint(run.checkpoint_dir, **extra)
    if resume:
        checkpoint.repair()
        try:
            checkpoint.load()
        except BaseException:
            collector.shutdown()
            raise
        state = LoopState.from_dict(extra["trainer_state"], config.train.success_streak)
        agent.learner.target_updater.counter = int(state.target_counter)
        if not single:
            explorer(policy).step(int(state.frames) // max(workers, 1))  # ε where the killed run left it
        if state.batches > 0:
            policy.eval()  # as the loop leaves it after every batch
        run.truncate_metrics(state.tracker.episodes)
    log = config.logger
    logger = RunLogger(log.backend, run.path, exp_name=run.path.name,
                       config=OmegaConf.to_container(OmegaConf.structured(config)), project=log.project,
                       mode=log.mode, run_id=state.logger_run_id, resume_step=int(state.frames) if resume else None)
    training = Training(config, run, agent, policy, collector, logger, checkpoint, state)
    if resume:
        _sync_weights(collector, agent.q_net, _shares_network(device, col["kind"]))
    return training


def explorer(policy: torch.nn.Module):
    """The policy's ε-greedy module (modules.make_policy puts it second)."""
    return policy[1]


def epsilon(policy: torch.nn.Module) -> float:
    return round(float(explorer(policy).eps), 6)


def _shares_network(device: torch.device, collector_kind: str) -> bool:
    """Whether the collector acts with the learner's own network, so that no weights need sending."""
    return device.type == "cpu" and collector_kind == "single"


def _sync_weights(collector, q_net: torch.nn.Module, shared: bool) -> None:
    if shared:
        return  # the policy shares the learner's network
    collector.update_policy_weights_(TensorDict.from_module(q_net).to("cpu"))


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
        _summarize(t)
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
    sync = partial(_sync_weights, t.collector, agent.q_net, _shares_network(t.device, t.config.collector["kind"]))
    skipped = not_replayed(agent.q_net)
    # Branch I's probe needs the replayed frames; without them there is nothing to probe.
    probe = None if "image" in skipped else partial(_probe_image, agent.q_net)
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
        _log_batch(t.logger, batch, rows, state, eps=eps, lr=agent.learner_cfg.lr_at(state.frames),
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


def _summarize(t: Training) -> None:
    """After the loop: the last checkpoint, then summary.json (Table training_forest's columns, branch I's effect).
    The final probe samples the replay before the greedy evaluation runs, as it always has, so that summary.json
    stays comparable with earlier runs'."""
    agent = t.agent
    if not t.checkpoint.exists():
        _save(t.checkpoint, t.state, agent.learner)
    summary = summarize(t.run.read_metrics(), t.state, t.config.train, algo=agent.algo, setting=t.config.setting,
                        precision=agent.learner.precision, seed=t.config.seed, env_config=asdict(agent.env_factory.env))
    summary["image_effect"] = final_image_effect(agent.q_net, agent.replay, not_replayed(agent.q_net),
                                                 agent.sequence_length, t.device)
    t.run.write_summary(summary)


def _probe_image(q_net: torch.nn.Module, samples: list) -> dict:
    """Branch I's zeros and effect on the decision over this batch's replayed states (no draw of its own, so the
    run's numbers stay those of a run without the probe): metrics.csv's image_* columns and the logger."""
    return image_effect(q_net, torch.cat(samples)).to_dict()


FINAL_PROBE_STATES = 1024


def final_image_effect(q_net: torch.nn.Module, replay, not_replayed: tuple, sequence_length: int | None,
                       device: torch.device) -> dict | None:
    """summary.json "image_effect": the trained network over `FINAL_PROBE_STATES` replayed states, each frame
    replaced by another state's (``foreign``) and by a blank one; None without branch I."""
    if "image" in not_replayed or len(replay) == 0:
        return None
    with warnings.catch_warnings():  # the replay's "conflicting batch_sizes" warning: the larger sample is meant
        warnings.simplefilter("ignore", UserWarning)
        states = as_sequences(replay.sample(FINAL_PROBE_STATES), sequence_length)
    effects = {r: image_effect(q_net, states.to(device), r) for r in REPLACEMENTS}
    return {r: e.to_dict() for r, e in effects.items() if e is not None} or None


def _log_batch(logger: RunLogger, batch, rows: list[dict], state: LoopState, *, eps: float, lr: float,
               log_images_every: int) -> None:
    step, tracker = state.frames, state.tracker
    scalars = {"train/loss": state.loss, "train/q_mean": state.q_mean,
               "train/epsilon": eps, "train/streak": tracker.streak,
               "train/episodes": tracker.episodes, "train/updates": state.updates,
               "train/lr": lr}
    probe = state.image_effect
    if probe:
        scalars.update({"train/image_zero_share": probe["zero_share"], "train/image_dead_units": probe["dead_units"],
                        "train/image_dq_over_spread": probe["dq_over_spread"],
                        "train/image_action_changed": probe["action_changed"]})
    if rows:
        scalars.update({"train/episode_reward": sum(r["reward"] for r in rows) / len(rows),
                        "train/episode_steps": sum(r["steps"] for r in rows) / len(rows),
                        "train/success_rate": sum(r["success"] for r in rows) / len(rows)})
    logger.log_scalars(scalars, step)
    if (state.batches - 1) % log_images_every == 0:  # the first batch, then every N
        last = batch.reshape(-1)[-1]
        logger.log_image("train/decision_map", last["decision_map"].repeat_interleave(8, 0)
                         .repeat_interleave(8, 1).numpy(), step)
        logger.log_image("train/camera", last["image"][0].numpy(), step)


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


__all__ = ["RunSettings", "Training", "TrainSettings", "TrainingDiverged", "build", "resolve_device", "summarize",
           "train", "validate"]
