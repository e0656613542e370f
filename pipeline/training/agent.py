"""The agent a config describes (network, learner with online + target nets and optimiser, replay, env factory),
built fresh for training or read back from a run directory, so that missions keep learning where training
stopped ("second phase", section "Learning Setting")."""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass, replace
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf
from torch.optim.swa_utils import AveragedModel

from envs import EnvConfig
from envs.factory import EnvFactory
from modules import Learner, LearnerConfig, NetworkConfig, check_algo, make_learner, make_q_network, recurrent_algo
from modules.plan_prior import PlanReturn
from pipeline.training.checkpoint import ReplayState, TrainCheckpoint
from pipeline.training.replay import NOT_REPLAYED, bf16_stored_keys, make_replay_buffer
from pipeline.training.run_config import MainConfig, main_config, merged, training_weather
from pipeline.training.run_dir import RunDirectory
from pipeline.training.update_step import UpdateStep, learner_device
from pipeline.training.weight_average import make_weight_average

AGENT_COMPONENTS = ("loss", "optimizer", "replay")
MODEL_DIR, MODEL_COMPONENTS = "model", ("loss", "optimizer")  # a protocol test's weights alone (no replay)


def not_replayed(q_net: torch.nn.Module) -> tuple:
    """Keys the replay leaves out: the raw frames always, the processed frame too when the network has no image
    branch (grid-only runs then keep 20 000 transitions in a few MB instead of a few GB)."""
    keys = list(NOT_REPLAYED)
    if "image" not in q_net.in_keys:
        keys += ["image", ("next", "image")]
    return tuple(keys)


@dataclass(frozen=True)
class AgentConfig:
    """What a config says about the agent, parsed and checked once (`agent_config`): the algorithm and what it
    implies, the network, the learner, the env and its weather."""

    algo: str
    recurrent: bool  # implied by the algorithm (modules.recurrent_algo): DRQN*'s primer and replayed slices
    network: NetworkConfig
    learner: LearnerConfig
    env: EnvConfig
    weather: str
    seed: int


def agent_config(config: MainConfig) -> AgentConfig:
    """What the `algo:`, `learner:` and `env:` nodes of `config` say together (one line naming the key otherwise).

    `algo.recurrent` follows from `algo.name`; a config that still gives it (runs saved by an earlier canopy) is
    accepted when it agrees."""
    algo = check_algo(config.algo.name)
    recurrent = recurrent_algo(algo)
    given = config.algo.recurrent
    if given is not None and given != recurrent:
        raise ValueError(f"algo.recurrent={str(given).lower()} contradicts algo.name={algo}, which is "
                         f"{'' if recurrent else 'not '}recurrent; leave algo.recurrent out, the algorithm "
                         "implies it")
    env = config.env.env()
    weather = training_weather(config.env.weather, env.render)
    try:
        EnvFactory(env, (), weather, config.seed)  # the weather's name, and whether there are frames for it
    except ValueError as err:
        raise ValueError(f"env.{err}") from None
    learner = config.learner
    if learner.prioritized and recurrent:
        raise ValueError(f"learner.prioritized=true needs a feed-forward algorithm (dqn, ddqn, eddqn); "
                         f"algo.name={algo} learns on DRQN*'s slices")
    network = config.algo.network()
    if network.camera_map and network.image_branch and network.sensed_free and not env.sense_neighbours:
        raise ValueError("algo.sensed_free=true trusts the neighbours the proximity sensor asks on arrival, and "
                         "env.sense_neighbours=false asks none: set algo.sensed_free=false")
    if network.camera_map and network.image_branch:  # its occupancy head learns from the env's labels
        env = replace(env, occupancy_labels=True)
    return AgentConfig(algo, recurrent, network, learner, env, weather, config.seed)


def env_factory(config: AgentConfig, extra_transforms: tuple = ()) -> EnvFactory:
    return EnvFactory(config.env, tuple(extra_transforms), config.weather, config.seed)


@dataclass
class Agent:
    config: MainConfig  # the whole config (a mission directory keeps it as its config.yaml)
    algo: str
    q_net: torch.nn.Module
    learner: Learner
    replay: object
    learner_cfg: LearnerConfig
    env_factory: EnvFactory
    sequence_length: int | None  # DRQN*: replayed slice length; None for feed-forward networks
    action_spec: object  # the env's action spec
    frames: int = 0  # env steps learned from so far (training, then missions): the schedules' clock
    acting_net: torch.nn.Module | None = None  # a CPU copy the policy acts with while the learner lives on a GPU
    weight_average: AveragedModel | None = None  # learner.weight_average (pipeline/training/weight_average.py)

    @property
    def actor(self) -> torch.nn.Module:
        """The network a policy acts with: the CPU copy where there is one, else the learner's own."""
        return self.q_net if self.acting_net is None else self.acting_net

    def update_step(self) -> UpdateStep:
        """A learning round on this agent's learner and replay (training's and an online mission's), which also
        feeds the weight average and the acting copy."""
        return UpdateStep(self.learner, self.replay, self.learner_cfg, self.sequence_length,
                          learner_device(self.learner), self.q_net, self.weight_average, self.acting_net)

    def checkpoint(self, path: Path, **extra) -> TrainCheckpoint:
        """A checkpoint of this agent (network, target, optimiser, replay) plus `extra` components at `path`."""
        return TrainCheckpoint(path, self.algo, loss=self.learner.loss, optimizer=self.learner.optimizer,
                               replay=ReplayState(self.replay), **extra)


def build_agent(main: MainConfig, device: torch.device | str = "cpu", config: AgentConfig | None = None, *,
                training: bool = False) -> Agent:
    """A fresh agent for `main` (its algo, env and learner; see `agent_config`, or `config` where the caller has
    already parsed it); the learner lives on `device`. A `training` agent also has what only training uses: the
    acting copy on the CPU where the learner lives elsewhere, and `learner.weight_average`'s average."""
    config = agent_config(main) if config is None else config
    algo, lcfg, recurrent = config.algo, config.learner, config.recurrent
    q_net = make_q_network(algo, network=config.network, plan_return=PlanReturn.of(lcfg.gamma, config.env.rewards))
    factory = env_factory(config, (q_net.make_tensordict_primer(),) if recurrent else ())
    proof = factory()
    action_spec = proof.action_spec
    proof.close()
    learner = make_learner(algo, q_net, config=lcfg, action_spec=action_spec, device=device)
    sequence_length = lcfg.sequence_length if recurrent else None
    replay = make_replay_buffer(lcfg.buffer_size, lcfg.batch_size, sequence_length=sequence_length,
                                bf16_keys=bf16_stored_keys(q_net.in_keys, learner.precision),
                                n_steps=lcfg.n_steps, gamma=lcfg.gamma,
                                priority=(lcfg.priority_alpha, lcfg.priority_beta) if lcfg.prioritized else None,
                                seed=config.seed)
    agent = Agent(main, algo, q_net, learner, replay, lcfg, factory, sequence_length, action_spec)
    if training:
        # Collection stays on the CPU; on a GPU box the policy is a CPU copy that receives the learner's weights.
        agent.acting_net = None if torch.device(device).type == "cpu" else copy.deepcopy(q_net).cpu()
        agent.weight_average = make_weight_average(q_net, lcfg)
    return agent


SAVED_BEFORE = {("algo", "image_activation"): "relu", ("learner", "image_lr_scale"): 1.0,
                ("learner", "clutter_weight"): 0.0, ("algo", "camera_map"): False,
                ("algo", "distance_plane"): False, ("algo", "value_iterations"): 0, ("algo", "camera_detour"): None,
                ("algo", "camera_head"): "dense", ("algo", "plan_prior"): False,
                ("algo", "camera_reach"): 5, ("algo", "plan_residual"): 1.0, ("algo", "plan_tie_break"): False,
                ("learner", "ahead_pos_weight"): 1.0, ("algo", "sensed_free"): False}
"""Keys that a run directory written before they existed lacks, and the value that run was trained with (its
defaults then): a saved run reads back as the agent it was, not as today's defaults."""


def saved_config(run: RunDirectory, typed: bool = True) -> MainConfig | DictConfig:
    """`run`'s config.yaml, with `SAVED_BEFORE`'s values for the keys it predates, as a `MainConfig` (`typed`) or
    as the node read (to merge overrides into, see `pipeline.training.build.resumed_config`)."""
    cfg = OmegaConf.load(run.path / "config.yaml")
    for (node, key), value in SAVED_BEFORE.items():
        if node in cfg and key not in cfg[node]:
            cfg[node][key] = value
    if not typed:
        return cfg
    try:
        return main_config(merged(cfg))
    except ValueError as err:
        raise ValueError(f"{run.path / 'config.yaml'}: {err}") from None


def load_agent(run_dir: str | Path, components: tuple[str, ...] = AGENT_COMPONENTS) -> tuple[RunDirectory, Agent]:
    """The agent saved in `run_dir/checkpoint` (a training run or a mission directory), on the CPU; `components`:
    what to read of it (``("loss",)``, the networks alone, for flights that do not learn: an image run's replay is
    about a gigabyte).

    Read-only: the checkpoint is verified against its checksums and never written (a run still training may
    hold the directory); checkpoints of an earlier canopy without checksums are read from a temporary copy.
    Networks alone can also come from a protocol test's directory, which keeps the weights without the replay in
    ``model/`` (`pipeline.evaluation.jobs`): the model that test left, for a frozen flight."""
    run = RunDirectory.existing(run_dir, key="checkpoint")
    source = run.checkpoint_dir
    if not source.is_dir() and (run.path / MODEL_DIR).is_dir():
        if not set(components) <= set(MODEL_COMPONENTS):
            raise ValueError(f"checkpoint={str(run_dir)!r} holds the weights alone ({MODEL_DIR}/, a protocol test's): "
                             "fly it with learn=false, or from a directory with checkpoint/")
        source = run.path / MODEL_DIR
    agent = build_agent(saved_config(run))
    agent.checkpoint(source).load(components=components, allow_legacy=True)
    agent.frames = learned_frames(run.path)
    return run, agent


def learned_frames(path: Path) -> int:
    """The env steps the agent saved in `path` has learned from: a training run's summary.json `env_steps`, a
    mission directory's mission.json `agent_frames` (0 where neither says: a run killed before its summary)."""
    for name, key in (("summary.json", "env_steps"), ("mission.json", "agent_frames")):
        if (Path(path) / name).is_file():
            return int(json.loads((Path(path) / name).read_text()).get(key) or 0)
    return 0
