"""Everything one training run needs, built from one config (`build`): the config checked whole first, then
the run directory, the agent (pipeline/training/agent.py), the collector's ε-greedy policy, the collector, the
checkpoint (a resumed run's state read back), the logger. `train` (pipeline/training/train.py) runs the loop."""

from __future__ import annotations

import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from tensordict.nn import TensorDictSequential
from torchrl.checkpoint import GlobalRNGState
from torchrl.collectors import BaseCollector

from envs.navigation import Outcome
from modules import make_policy
from pipeline.collection.collectors import CollectorSettings, check_collector, collector_from
from pipeline.training.agent import Agent, AgentConfig, agent_config, build_agent, saved_config
from pipeline.training.checkpoint import TrainCheckpoint
from pipeline.training.env_replay import CollectorState
from pipeline.training.episodes import EpisodeTracker
from pipeline.training.loggers import RunLogger
from pipeline.training.loop_state import LoopState
from pipeline.training.run_config import MainConfig, main_config, merged, to_yaml
from pipeline.training.run_dir import RunDirectory
from pipeline.training.update_step import learner_device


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


class Checked(NamedTuple):
    """What `validate` checked, each once per run, for `build` to go on with."""

    agent: AgentConfig
    device: torch.device  # the learner's
    collector: CollectorSettings


def validate(config: MainConfig) -> Checked:
    """Check what no single node can before anything is built or written (each node checked its fields when
    `main_config` built it): the device, the agent's nodes together, the collector, n-step replay against both."""
    device = resolve_device(config.device)
    agent = agent_config(config)
    col = config.collector
    if "kind" not in col:
        raise ValueError("collector.kind has no value: pick a collector (collector=single)")
    collector = check_collector(col["kind"], col.get("workers"), col.get("frames_per_batch"), col)
    _check_n_steps(agent, col)
    return Checked(agent, device, collector)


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
    checked = validate(config)
    if resume:
        run = RunDirectory.existing(resume, lock=True)
    else:
        run = RunDirectory.create(config.run.root, checked.agent.algo, config.seed, config.run.dir)
    try:
        if not resume:
            run.write_config(to_yaml(config))
        return _build(config, run, checked, bool(resume))
    except BaseException:
        run.release()
        if not resume:
            run.discard_if_unused()
        raise


def _build(config: MainConfig, run: RunDirectory, checked: Checked, resume: bool) -> Training:
    learner_cfg, col = checked.agent.learner, checked.collector
    torch.manual_seed(config.seed)
    agent = build_agent(config, checked.device, checked.agent, training=True)
    workers = col.workers
    # ε anneals in each worker over its share of the frames (modules/exploration.py).
    policy = make_policy(agent.actor, epsilon=learner_cfg.epsilon_train, correction=False,
                         action_spec=agent.action_spec, greedy_masked=learner_cfg.greedy_masked,
                         epsilon_start=learner_cfg.epsilon_start,
                         anneal_frames=-(-learner_cfg.epsilon_anneal_frames // max(workers, 1)),
                         epsilon_revisit=learner_cfg.epsilon_revisit, revisit_code=int(Outcome.REVISIT))
    collector = collector_from(col, agent.env_factory, policy, seed=config.seed)
    state = LoopState(tracker=EpisodeTracker(config.train.success_streak), logger_run_id=uuid.uuid4().hex[:16])
    single = col.kind == "single"
    extra = dict(trainer_state=state.to_dict(), rng=GlobalRNGState())  # the checkpoint's JSON carrier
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
        sync_weights(collector, agent.q_net, shares_network(checked.device, col.kind))
    return training


def explorer(policy: torch.nn.Module):
    """The policy's ε-greedy module (modules.make_policy puts it second)."""
    return policy[1]


def epsilon(policy: torch.nn.Module) -> float:
    return round(float(explorer(policy).eps), 6)


def shares_network(device: torch.device, collector_kind: str) -> bool:
    """Whether the collector acts with the learner's own network, so that no weights need sending."""
    return device.type == "cpu" and collector_kind == "single"


def sync_weights(collector, q_net: torch.nn.Module, shared: bool) -> None:
    if shared:
        return  # the policy shares the learner's network
    collector.update_policy_weights_(TensorDict.from_module(q_net).to("cpu"))


__all__ = ["Checked", "Training", "build", "explorer", "resolve_device", "resumed_config", "shares_network",
           "sync_weights", "validate"]
