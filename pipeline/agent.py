"""The agent a config describes (network, learner with online + target nets and optimiser, replay, env factory),
built fresh for training or read back from a run directory, so that missions keep learning where training
stopped ("second phase", section "Learning Setting")."""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

from envs import EnvConfig
from modules import Learner, LearnerConfig, NetworkConfig, check_algo, make_learner, make_q_network
from pipeline.checkpoint import ReplayState, TrainCheckpoint
from pipeline.config_check import build, check_fields, prefixed
from pipeline.env_factory import EnvFactory
from pipeline.replay import NOT_REPLAYED, bf16_stored_keys, make_replay_buffer
from pipeline.run_dir import RunDirectory

AGENT_COMPONENTS = ("loss", "optimizer", "replay")


def learner_config(cfg: DictConfig) -> LearnerConfig:
    """The `learner:` node as a LearnerConfig; unknown keys and wrong types fail with the key named."""
    values = OmegaConf.to_container(cfg.learner, resolve=True) if "learner" in cfg else {}
    check_fields(LearnerConfig, values, "learner")
    if "betas" in values:
        values["betas"] = tuple(values["betas"])
    return build(LearnerConfig, values, "learner")


NETWORK_KEYS = tuple(f.name for f in fields(NetworkConfig))  # algo.map_branch, algo.image_branch, algo.visit_plane


def network_config(cfg: DictConfig) -> NetworkConfig:
    """The network fields of the `algo:` node (map_branch, image_branch, visit_plane) as a NetworkConfig."""
    algo = OmegaConf.to_container(cfg.algo, resolve=True) if "algo" in cfg else {}
    return build(NetworkConfig, {k: algo[k] for k in NETWORK_KEYS if k in algo}, "algo")


def not_replayed(q_net: torch.nn.Module) -> tuple:
    """Keys the replay leaves out: the raw frames always, the processed frame too when the network has no image
    branch (grid-only runs then keep 20 000 transitions in a few MB instead of a few GB)."""
    keys = list(NOT_REPLAYED)
    if "image" not in q_net.in_keys:
        keys += ["image", ("next", "image")]
    return tuple(keys)


def env_config(cfg: DictConfig) -> EnvConfig:
    """The `env:` node as an EnvConfig (its `weather` key belongs to the transforms, see `env_factory`)."""
    values = OmegaConf.to_container(cfg.env, resolve=True) if "env" in cfg else {}
    values.pop("weather", None)
    check_fields(EnvConfig, values, "env")
    try:
        return EnvConfig.from_dict(values)
    except ValueError as err:
        raise ValueError(prefixed(str(err), "env", [f.name for f in fields(EnvConfig)])) from None


def env_factory(cfg: DictConfig, extra_transforms: tuple = ()) -> EnvFactory:
    weather = str(cfg.env.get("weather", "none")) if "env" in cfg else "none"
    return EnvFactory(env_config(cfg), tuple(extra_transforms), weather, int(cfg.get("seed", 0)))


@dataclass
class Agent:
    cfg: DictConfig
    algo: str
    q_net: torch.nn.Module
    learner: Learner
    replay: object
    learner_cfg: LearnerConfig
    env_factory: EnvFactory
    sequence_length: int | None  # DRQN*: replayed slice length; None for feed-forward networks
    action_spec: object  # the env's action spec

    def checkpoint(self, path: Path, **extra) -> TrainCheckpoint:
        """A checkpoint of this agent (network, target, optimiser, replay) plus `extra` components at `path`."""
        return TrainCheckpoint(path, self.algo, loss=self.learner.loss, optimizer=self.learner.optimizer,
                               replay=ReplayState(self.replay), **extra)


def build_agent(cfg: DictConfig, device: torch.device | str = "cpu") -> Agent:
    """A fresh agent for `cfg` (algo, env, learner nodes); the learner lives on `device`."""
    algo = check_algo(str(cfg.algo.name))
    lcfg = learner_config(cfg)
    recurrent = bool(cfg.algo.recurrent)
    q_net = make_q_network(algo, network=network_config(cfg))
    factory = env_factory(cfg, (q_net.make_tensordict_primer(),) if recurrent else ())
    proof = factory()
    action_spec = proof.action_spec
    proof.close()
    learner = make_learner(algo, q_net, config=lcfg, action_spec=action_spec, device=device)
    sequence_length = lcfg.sequence_length if recurrent else None
    replay = make_replay_buffer(lcfg.buffer_size, lcfg.batch_size, sequence_length=sequence_length,
                                bf16_keys=bf16_stored_keys(q_net.in_keys, learner.precision))
    return Agent(cfg, algo, q_net, learner, replay, lcfg, factory, sequence_length, action_spec)


def load_agent(run_dir: str | Path) -> tuple[RunDirectory, Agent]:
    """The agent saved in `run_dir/checkpoint` (a training run or a mission directory), on the CPU.

    Read-only: the checkpoint is verified against its checksums and never written (a run still training may
    hold the directory); checkpoints of an earlier canopy without checksums are read from a temporary copy."""
    run = RunDirectory.existing(run_dir, key="checkpoint")
    agent = build_agent(OmegaConf.load(run.path / "config.yaml"))
    agent.checkpoint(run.checkpoint_dir).load(components=AGENT_COMPONENTS, allow_legacy=True)
    return run, agent
