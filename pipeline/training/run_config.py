"""The main job's config as one typed record, `MainConfig`: hydra's schema for recipes/config/eddqn_forest.yaml
(registered in hydra's ConfigStore as `eddqn_forest_schema`, the first entry of its defaults list) and what
library code takes once `main_config` has turned a composed config into it.

Each default is written once, in its dataclass (`NetworkConfig`, `LearnerConfig`, `EnvConfig` and the settings
below); the YAML files hold the config groups, the comments and the `settings=paper` delta. Each range check lives
with its field (`__post_init__`); the types are checked by `pipeline.training.config_check` against these
annotations, and hydra's refusals are reworded in `pipeline.cli.command_line`, so a bad value is one line naming
its key.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any

from omegaconf import MISSING, DictConfig, OmegaConf

from envs import EnvConfig
from envs.checks import check_int, check_number
from modules import LearnerConfig, NetworkConfig
from pipeline.evaluation.mission import LOOP_LIMIT, RETARGET_FAILED
from pipeline.training.config_check import build, check_value, prefixed, unknown_keys

SCHEMA = "eddqn_forest_schema"
"""The ConfigStore name of `MainConfig`, the first entry of eddqn_forest.yaml's defaults list."""


@dataclass(frozen=True)
class AlgoSettings(NetworkConfig):
    """The `algo:` node: the algorithm (`algo=<name>` picks recipes/config/algo/<name>.yaml) and its network."""

    name: str = MISSING
    """dqn | ddqn | eddqn | drqn100 | drqn1000 (modules.ALGOS); the defaults list picks ddqn."""
    recurrent: bool | None = None
    """Implied by `name`; runs saved by an earlier canopy still give it, accepted when it agrees."""

    def network(self) -> NetworkConfig:
        return NetworkConfig(**{f.name: getattr(self, f.name) for f in fields(NetworkConfig)})


@dataclass(frozen=True)
class EnvSettings(EnvConfig):
    """The `env:` node: an `EnvConfig` plus the weather transform on its frames (envs/weather.py)."""

    weather: str = "none"
    """snow15 | snow30 | dust15 | dust30 | fog15 | fog30 | none."""

    def env(self) -> EnvConfig:
        return EnvConfig(**{f.name: getattr(self, f.name) for f in fields(EnvConfig)})


@dataclass(frozen=True)
class TrainSettings:
    """The `train:` node: when the loop stops, how much it learns per batch, how often it writes."""

    success_streak: int = 50
    """Stop after this many consecutive successful decision-map episodes (the paper: 50)."""
    max_episodes: int = 1500
    """The paper's cap of 1 500 iterations, read as decision-map episodes."""
    max_frames: int | None = None
    """An optional cap on env steps (tests and smoke runs)."""
    min_frames: int = 30000
    """Train on past the criterion to this many env steps, then stop at the next streak (the paper: 0, stop at the
    first; the policy there is still poor on unseen maps, docs/results.md)."""
    max_minutes: float | None = None
    """An optional cap on wall time (benchmarks/time_to_solve.py)."""
    updates_per_batch: int = 4
    """Gradient updates after each collected batch (one per 8 frames)."""
    warmup_frames: int = 64
    """Updates start once the replay holds this many transitions."""
    checkpoint_every: int = 250
    """Batches between checkpoints (one is also written at the end); each holds the replay."""
    log_images_every: int = 50
    """Batches between decision-map / camera frames sent to the logger."""
    image_probe_every: int = 10
    """Batches between probes of branch I (metrics.csv image_*); 0: off."""

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "max_minutes":
                check_number("train.max_minutes", self.max_minutes, positive=True, nullable=True)
                continue
            minimum = 0 if f.name in ("warmup_frames", "updates_per_batch", "min_frames", "image_probe_every") else 1
            check_int(f"train.{f.name}", getattr(self, f.name), minimum, nullable=f.name == "max_frames")


@dataclass(frozen=True)
class EvaluationSettings:
    """The `evaluation:` node: the greedy evaluation after training and the evaluation mission."""

    episodes: int = 200
    """Greedy (ε = 0) decision maps on an unseen forest after training; 0 skips it."""
    world_seed: int | None = None
    """The unseen forest; None: env.seed + 1000."""
    mission_distance: float = 100.0
    """F100."""
    max_decision_maps: int = 60
    """The mission fails when it needs more decision maps than this."""
    correction: bool = True
    """The action-control correction, as in the paper's missions."""
    learn: bool = False
    """Keep learning online during the mission (issue 5's missions do)."""
    video: bool = True
    """Write the mission's camera frames as a GIF in the run directory."""
    loop_limit: int | None = LOOP_LIMIT
    """A decision map fails once the UAV enters one of its cells a 4th time (None: off; a departure)."""
    retarget_failed: bool = RETARGET_FAILED
    """A failed map's T_cell is set aside until a map succeeds closer to ĝ (a departure from the paper)."""

    def __post_init__(self) -> None:
        check_int("episodes", self.episodes, 0)
        if self.mission_distance < 2:
            raise ValueError(f"mission_distance must be a number of metres >= 2; got {self.mission_distance!r}")
        check_int("max_decision_maps", self.max_decision_maps, 1)
        check_int("loop_limit", self.loop_limit, 1, nullable=True)


@dataclass(frozen=True)
class RunSettings:
    """The `run:` node: where run directories go, and whether progress bars are drawn."""

    root: str = "runs"
    """Run directories go to <root>/<date>-<algo>-<seed>/."""
    dir: str | None = None
    """An explicit run directory (tests); None: <root>/<date>-<algo>-<seed>."""
    progress: bool = True
    """tqdm progress bars."""


@dataclass(frozen=True)
class LoggerSettings:
    """The `logger:` node (`logger=<backend>` picks recipes/config/logger/<backend>.yaml)."""

    backend: str = MISSING
    """wandb | csv | tensorboard | none; metrics.csv and summary.json are written whatever the logger."""
    project: str = "canopy"
    """The wandb project."""
    mode: str = "offline"
    """wandb: offline (`wandb sync` uploads later) | online."""

    def __post_init__(self) -> None:
        from pipeline.training.loggers import check_logger

        if self.backend != MISSING:
            check_logger(dataclasses.asdict(self))


@dataclass(frozen=True)
class MainConfig:
    """The main job's whole config (recipes/eddqn_forest.py): one field per node of eddqn_forest.yaml."""

    algo: AlgoSettings = field(default_factory=AlgoSettings)
    env: EnvSettings = field(default_factory=EnvSettings)
    collector: dict[str, Any] = field(default_factory=lambda: dict(kind="single", workers=1, frames_per_batch=32))
    """kind (recipes/config/collector/<kind>.yaml), workers, frames_per_batch (env steps per collected batch) and
    the kind's options (pipeline.collection.collectors.OPTIONS, their defaults)."""
    logger: LoggerSettings = field(default_factory=LoggerSettings)
    train: TrainSettings = field(default_factory=TrainSettings)
    learner: LearnerConfig = field(default_factory=LearnerConfig)
    evaluation: EvaluationSettings = field(default_factory=EvaluationSettings)
    run: RunSettings = field(default_factory=RunSettings)
    seed: int = 0
    """Seeds torch, the collector's envs and the episode generator."""
    device: str = "auto"
    """auto: CUDA for the learner when present (collection stays on CPU), else cpu."""
    resume: str | None = None
    """A run directory to continue from its last checkpoint."""
    setting: str = "tuned"
    """tuned (the defaults) | paper (settings=paper)."""


NODES = tuple(f.name for f in fields(MainConfig))
_HINTS = typing.get_type_hints(MainConfig)


def schema() -> DictConfig:
    """`MainConfig` as an OmegaConf node hydra can merge the YAML and the overrides into (frozen dataclasses make
    read-only nodes; the record is frozen once `main_config` builds it)."""
    node = OmegaConf.structured(MainConfig)
    _writable(node)
    return node


def _writable(node: Any) -> None:
    if OmegaConf.is_config(node):
        node._set_flag("readonly", None)
        for key in node.keys() if OmegaConf.is_dict(node) else range(len(node)):
            child = node._get_node(key)
            _writable(child)


def register() -> None:
    """`MainConfig` in hydra's ConfigStore as `eddqn_forest_schema` (idempotent)."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name=SCHEMA, node=schema())


register()


def hint(key: str) -> Any:
    """The annotation of the dotted config `key` in `MainConfig` (`learner.gamma` -> float); `None` for a key the
    schema does not type (inside `collector`, or not a key), `dict` for the untyped collector node itself."""
    owner, hints = MainConfig, _HINTS
    parts = key.split(".")
    for i, part in enumerate(parts):
        if part not in hints:
            return None
        annotation = hints[part]
        if i == len(parts) - 1:
            return annotation
        if not (dataclasses.is_dataclass(annotation) and isinstance(annotation, type)):
            return None
        owner, hints = annotation, typing.get_type_hints(annotation)
    return owner


def node_fields(key: str) -> list[str] | None:
    """The fields of the dataclass node at dotted `key` ('' for the root), or None when it is no typed node."""
    annotation = MainConfig if key == "" else hint(key)
    if dataclasses.is_dataclass(annotation) and isinstance(annotation, type):
        return [f.name for f in fields(annotation)]
    return None


def _values(cfg: Any, key: str) -> dict:
    node = cfg[key] if key in cfg else None
    return OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else dict(node or {})


def main_config(cfg: DictConfig | MainConfig) -> MainConfig:
    """The one place a composed config becomes typed: every value checked against its field (one line naming the
    key otherwise), each node built as its dataclass. A `MainConfig` is checked the same way."""
    if isinstance(cfg, MainConfig):
        cfg = OmegaConf.structured(cfg)
    missing = sorted(k for k in cfg if OmegaConf.is_missing(cfg, k))
    if missing:
        raise ValueError(f"{missing[0]} has no value: give it on the command line ({missing[0]}=...)")
    unknown_keys("", list(cfg.keys()), list(NODES))
    for key in ("seed", "device", "setting", "resume"):
        if key in cfg:
            check_value(key, cfg[key], _HINTS[key])
    algo = _values(cfg, "algo")
    check_value("algo.name", algo.get("name", MISSING), str)
    if algo.get("name") in (None, MISSING):
        raise ValueError("algo.name has no value: give it on the command line (algo=ddqn)")
    for key in ("map_convs",):
        if key in algo:
            check_value(f"algo.{key}", algo[key], tuple[int, ...])
    env = _values(cfg, "env")
    for name in ("start", "goal"):
        if env.get(name) is not None:
            env[name] = tuple(env[name])
    try:
        env_settings = EnvSettings.from_dict(env) if _checked(EnvSettings, env, "env") else None
    except ValueError as err:
        raise ValueError(prefixed(str(err), "env", [f.name for f in fields(EnvSettings)])) from None
    scalars = {k: cfg[k] for k in ("seed", "device", "resume", "setting") if k in cfg}
    return MainConfig(
        algo=build(AlgoSettings, algo, "algo"),
        env=env_settings,
        collector=_values(cfg, "collector"),
        logger=build(LoggerSettings, _values(cfg, "logger"), "logger"),
        train=build(TrainSettings, _values(cfg, "train"), "train"),
        learner=learner_config(_values(cfg, "learner")),
        evaluation=build(EvaluationSettings, _values(cfg, "evaluation"), "evaluation"),
        run=build(RunSettings, _values(cfg, "run"), "run"),
        **scalars)


def learner_config(values: dict) -> LearnerConfig:
    """A `learner:` node's values as a LearnerConfig (the main job's, recipes/q_value_decay.py's)."""
    values = dict(values)
    if "betas" in values:
        check_value("learner.betas", values["betas"], tuple[float, float])
        values["betas"] = tuple(values["betas"])
    return build(LearnerConfig, values, "learner")


def _checked(cls: type, values: dict, node: str) -> bool:
    from pipeline.training.config_check import check_fields

    check_fields(cls, values, node)
    return True


def to_yaml(config: MainConfig) -> str:
    """`config` as the YAML a run directory keeps (config.yaml), which `main_config` reads back."""
    return OmegaConf.to_yaml(OmegaConf.structured(config))


def merged(*configs: Any) -> DictConfig:
    """`configs` merged onto the schema, in order (a saved config.yaml, then overrides): a key the schema does not
    have, or a value its field cannot hold, is one line naming the key."""
    from omegaconf.errors import OmegaConfBaseException

    try:
        return OmegaConf.merge(schema(), *configs)
    except OmegaConfBaseException as err:
        raise ValueError(reworded(err)) from None


def reworded(err: BaseException) -> str:
    """One line for OmegaConf's refusal of a key or value of `MainConfig` (a wrong type, a key no node has)."""
    text = str(err)
    key = getattr(err, "full_key", None) or ""
    first = text.splitlines()[0] if text else type(err).__name__
    if "not in" in first or "Key '" in first and "not" in first:
        parent, _, leaf = key.rpartition(".")
        names = node_fields(parent)
        if names is not None:
            where = f"{parent} option(s)" if parent else "option(s)"
            return f"unknown {where} {leaf}; allowed: {', '.join(sorted(names))}"
    annotation = hint(key) if key else None
    value = getattr(err, "value", None)  # hydra sets none; the message quotes it
    quoted = first.split("'", 2)
    if annotation is not None and value is None and len(quoted) == 3 and first.startswith("Value '"):
        value = quoted[1]
    if annotation is not None and value is not None:
        try:
            check_value(key, value, annotation)
        except ValueError as bad:
            return str(bad)
    return f"{key}: {first}" if key else first


def check_overrides(overrides: Sequence[str]) -> list[str]:
    """Command-line overrides of the main job against `MainConfig`'s annotations, before hydra applies them (hydra
    converts 'yes' or 2 into a bool, 3 into a string): one line naming the key for a value of the wrong type or a
    key its node does not have. Returns them with `+` dropped where the key is the schema's already (hydra
    refuses to add a key that exists; `+env.rewards.visited=-0.04` means to set it)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(list(overrides))
    out = []
    for text, override in zip(overrides, parsed):
        key = override.key_or_group
        if override.package is not None or override.is_delete() or override.is_sweep_override():
            out.append(text)
            continue
        parent, _, leaf = key.rpartition(".")
        names = node_fields(parent) if parent else None
        if names is not None and leaf not in names:
            if override.is_add():
                raise ValueError(f"unknown {parent} option(s) {leaf}; allowed: {', '.join(sorted(names))}")
            raise ValueError(f"{key} is not a key of the config; {parent}'s keys: {', '.join(sorted(names))}")
        if not parent and override.is_add() and key not in NODES:
            raise ValueError(f"unknown option(s) {key}; allowed: {', '.join(sorted(NODES))}")
        annotation = hint(key)
        typed_node = dataclasses.is_dataclass(annotation) and isinstance(annotation, type)
        if annotation is not None and not typed_node and typing.get_origin(annotation) is not dict:
            check_value(key, _plain(override.value()), annotation)
        out.append(text[1:] if override.is_add() and annotation is not None else text)
    return out


def _plain(value: Any) -> Any:
    """An override's parsed value as plain Python (hydra's parser returns its own str subclasses for quoted ones)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return str(value) if isinstance(value, str) else value
