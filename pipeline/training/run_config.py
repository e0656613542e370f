"""The main job's config as one typed record, `MainConfig`: hydra's schema for recipes/config/eddqn_forest.yaml
(registered in hydra's ConfigStore as `eddqn_forest_schema`, the first entry of its defaults list, by
`pipeline.training.config_schema`) and what library code takes once `main_config` has turned a composed config
into it.

Each default is written once, in its dataclass (`NetworkConfig`, `LearnerConfig`, `EnvConfig` and the settings
below); the YAML files hold the config groups and the comments, `PAPER_SETTINGS` the `settings=paper` delta. Each
range check lives with its field (`__post_init__`); the types are checked by `pipeline.training.config_check`
against these annotations, and each command-line override against its field and each group choice against the
group's options before hydra composes (`pipeline.training.config_schema`), so a bad value is one line naming its
key.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from omegaconf import MISSING, DictConfig, OmegaConf

from envs import EnvConfig
from envs.checks import check_int, check_number
from envs.config import LOOP_LIMIT, RETARGET_FAILED, RETARGET_STALLED
from modules import LearnerConfig, NetworkConfig
from modules.configs import PAPER_LEARNER, PAPER_NETWORK
from pipeline.training.config_schema import compose as compose_config
from pipeline.training.config_schema import construct, merged_onto, register

CONFIG_NAME = "eddqn_forest"
"""recipes/config/eddqn_forest.yaml, whose defaults list starts with `MainConfig` (`eddqn_forest_schema`)."""
RECIPE_CONFIG_DIR = Path(__file__).resolve().parents[2] / "recipes" / "config"  # the recipes' YAML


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

    weather: str = "auto"
    """The weather the agent trains in: snow15 | snow30 | dust15 | dust30 | fog15 | fog30 | none, or snow|dust|fog at
    any percentage (fog50), or names joined by + (none+none+fog15): a mix drawn afresh for each decision map, repeats
    weighing a name. auto (the default): `TRAINING_WEATHER` where the env renders, none in grid-only runs (a run's
    config.yaml names the one resolved). Missions and Tests I-X fly their own weather whatever the training's."""

    def env(self) -> EnvConfig:
        return EnvConfig(**{f.name: getattr(self, f.name) for f in fields(EnvConfig)})


TRAINING_WEATHER = "none+none+snow15+snow30+dust15+dust30+fog15+fog30"
"""`env.weather=auto`'s mix where there are frames: clear one decision map in four, each of the paper's six weathers
one in eight. A departure from the paper, which trains in clear weather: a camera head trained in clear weather only
reads light dust and snow as walls (two clear-trained models' paired F400 flights: dust +111 to +1 151 steps over
clear, every dust flight of one of them failed) and goes blind in fog; trained across them it flies each weather
within a few steps of clear (docs/results.md, "A camera trained across weathers")."""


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
    """Gradient updates after each collected batch: one per 8 frames (8: ~10 % fewer frames to the criterion, twice
    the learning time)."""
    warmup_frames: int = 64
    """Updates start once the replay holds this many transitions."""
    checkpoint_every: int = 250
    """Batches between checkpoints (one is also written at the end); each holds the replay: 0.57 GB with images in
    bf16, ~8 s to write, seal and verify on 2 cores."""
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
    """F100, flown in clear weather whatever `env.weather` the run trained in (as the paper's Test I)."""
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
    retarget_stalled: bool = RETARGET_STALLED
    """So is a T_cell reached without getting closer to ĝ (a wall wider than m̂; a departure from the paper)."""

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


register(CONFIG_NAME, MainConfig)


PAPER_SETTINGS = {
    "setting": "paper",
    "algo": PAPER_NETWORK,  # Table network_structure as written
    "learner": PAPER_LEARNER,  # Table hyper-parameters as written
    # T_cell the cell of m̂ ∩ T_sa closest to ĝ whether or not it can be reached; only bumped-into obstacles recorded;
    # m̂ shows every cell flown since the mission began (the earlier literal reading)
    "env": {"reachable_target": False, "sense_neighbours": False, "route_memory": "mission", "weather": "none"},
    "train": {"min_frames": 0},  # stop at the first 50 in a row
    # a looping decision map runs to its step limit, and the next one may aim at the same T_cell
    "evaluation": {"loop_limit": None, "retarget_failed": False, "retarget_stalled": False},
}
"""`settings=paper`: the paper's literal settings, where they differ from the defaults (which learn; docs/results.md
says why each differs). Agents do not reach the criterion with them. `python recipes/eddqn_forest.py settings=paper
algo=eddqn` is the paper's main job as written. The one place these values are written: hydra's `settings` group
holds this node (`register_settings`), and `NetworkConfig.paper()` / `LearnerConfig.paper()` read its parts."""


def register_settings() -> None:
    """hydra's `settings` group: `tuned` (the dataclasses' defaults, nothing to change) and `paper`, merged at the
    top level after the recipe's own values (the defaults list puts `settings` after `_self_`)."""
    from hydra.core.config_store import ConfigStore

    store = ConfigStore.instance()
    store.store(group="settings", name="tuned", node={}, package="_global_")
    store.store(group="settings", name="paper", node=PAPER_SETTINGS, package="_global_")


register_settings()


CHOICES = {"algo.name": "algo=ddqn", "logger.backend": "logger=csv"}
"""Values a config group's file gives (no default in the dataclass): what to pick when one is missing."""


def main_config(cfg: DictConfig | MainConfig) -> MainConfig:
    """The one place a composed config becomes typed: every value checked against its field (one line naming the
    key otherwise), each node built as its dataclass. A `MainConfig` is checked the same way."""
    node = OmegaConf.structured(cfg) if isinstance(cfg, MainConfig) else cfg
    values = OmegaConf.to_container(node, resolve=True)
    for key, pick in CHOICES.items():
        parent, _, leaf = key.partition(".")
        if values.get(parent, {}).get(leaf, MISSING) == MISSING:
            raise ValueError(f"{key} has no value: pick one on the command line ({pick})")
    missing = sorted(k for k, v in values.items() if v == MISSING)
    if missing:
        raise ValueError(f"{missing[0]} has no value: give it on the command line ({missing[0]}=...)")
    env = values.get("env", {})  # auto resolved here, so that a run's config.yaml names the weather it trained in
    env["weather"] = training_weather(env.get("weather", EnvSettings.weather), env.get("render", EnvSettings.render))
    return construct(MainConfig, values)


def training_weather(weather: str, render: bool) -> str:
    """`env.weather` with auto resolved: `TRAINING_WEATHER` where the env renders, none without frames."""
    if weather != "auto":
        return weather
    return TRAINING_WEATHER if render else "none"


def to_yaml(config: MainConfig) -> str:
    """`config` as the YAML a run directory keeps (config.yaml), which `main_config` reads back."""
    return OmegaConf.to_yaml(OmegaConf.structured(config))


def merged(*configs: Any) -> DictConfig:
    """`configs` merged onto `MainConfig`'s schema in order (a saved config.yaml, then overrides)."""
    return merged_onto(MainConfig, *configs)


def compose_main(overrides: Sequence[str] = (), config_dir: str | Path = RECIPE_CONFIG_DIR) -> MainConfig:
    """The main job's config (recipes/config/eddqn_forest.yaml) with `overrides`, composed by hydra, typed."""
    return main_config(compose_config(config_dir, CONFIG_NAME, overrides))
