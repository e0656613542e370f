"""The typed configs of the recipes beside the main job (whose `MainConfig` lives in
pipeline/training/run_config.py): each is the schema of its YAML (registered in hydra's ConfigStore as
`<name>_schema`, the first entry of the YAML's defaults list), each default written once, here, and each range
check with its field (`__post_init__`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from omegaconf import MISSING

from envs.checks import check_int
from envs.config import MODES
from envs.navigation import ROUTE_MEMORIES
from modules import LearnerConfig, check_algo
from pipeline.evaluation.jobs import MissionRules
from pipeline.evaluation.launchers import LauncherConfig
from pipeline.evaluation.mission import (
    LOOP_LIMIT,
    RETARGET_FAILED,
    RETARGET_STALLED,
    TEST_SEQUENCE,
    check_flight_budget,
    mission_spec,
)
from pipeline.training.config_schema import register
from pipeline.training.run_config import LoggerSettings


@dataclass(frozen=True)
class MissionSettings:
    """recipes/config/mission.yaml: a mission from a trained model (recipes/mission.py)."""

    checkpoint: str = MISSING
    """A training run directory, or an earlier mission directory."""
    mission: str = "F100"
    """F100 | F400 | s15 | d15 | f15 | s30 | d30 | f30 | P400 | S400 (| P100 | S100)."""
    mode: str = "multirotor"
    """multirotor (quadrotor physics, the paper's missions) | computer_vision."""
    seed: int = 0
    """Episode and weather seed."""
    learn: bool = True
    """Online learning: one mini-batch update after each decision map (Algorithm 1)."""
    correction: bool = True
    """The action-control correction."""
    max_decision_maps: int = 400
    """The mission fails when it needs more decision maps than this."""
    max_steps: int | None = None
    """Override the decision-map step limit of the training config."""
    loop_limit: int | None = LOOP_LIMIT
    """A decision map fails once the UAV enters one of its cells more than this often (None: off)."""
    retarget_failed: bool = RETARGET_FAILED
    """Failed maps' T_cells are set aside until a map succeeds closer to ĝ (None + False: the paper's rule)."""
    retarget_stalled: bool = RETARGET_STALLED
    """So are T_cells reached without getting closer to ĝ (a wall wider than m̂; false: the paper's rule)."""
    route_memory: str | None = None
    """The route m̂ shows: None keeps the run's env.route_memory | decision_map | mission."""
    max_flight_time_s: float | None = None
    """The flight budget: the mission fails once a decision map ends past this much simulated flight (None: none)."""
    video: bool = True
    """Write the camera frames as a GIF."""
    out: str | None = None
    """The mission directory; None: <checkpoint>/missions/<mission>-<date>."""
    progress: bool = True
    """A progress bar over the decision maps."""

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}; got {self.mode!r}")
        check_int("max_decision_maps", self.max_decision_maps, 1)
        check_int("max_steps", self.max_steps, 1, nullable=True)
        check_int("loop_limit", self.loop_limit, 1, nullable=True)
        check_flight_budget("max_flight_time_s", self.max_flight_time_s)
        if self.route_memory is not None and self.route_memory not in ROUTE_MEMORIES:
            raise ValueError(f"route_memory must be null or one of {', '.join(ROUTE_MEMORIES)}; "
                             f"got {self.route_memory!r}")
        mission_spec(self.mission)


@dataclass(frozen=True)
class TraceSettings:
    """recipes/config/trace_policy.yaml: a trained agent's moves step by step (recipes/trace_policy.py)."""

    checkpoint: str = MISSING
    """A training run directory, or a mission directory."""
    episodes: int = 3
    """Decision-map episodes to trace."""
    epsilon: float | None = None
    """The exploration rate; None: the training value (learner.epsilon_train)."""
    correction: bool = False
    """The action-control correction (off while training in the paper, on in missions)."""
    seed: int = 0
    """Episode and ε seed."""
    max_steps: int | None = None
    """Override the decision-map step limit of the training config."""
    csv: str | None = None
    """Also write every step as a row of this CSV file."""


NEXT_STATES = ("shuffled", "same")


@dataclass(frozen=True)
class QValueRunSettings:
    root: str = "runs/q_value_decay"
    """Run directories go to <root>/<date>-q_value_decay-<seed>/."""
    dir: str | None = None
    """An explicit run directory (tests)."""


@dataclass(frozen=True)
class QValueDecaySettings:
    """recipes/config/q_value_decay.yaml: the Q-value decay experiment (recipes/q_value_decay.py)."""

    seed: int = 0
    samples: int = 100
    """State-action pairs, all rewarded as a free cell."""
    reward: float = -0.04
    """r_valid of Eq. (1)."""
    rounds: int = 40
    """Update rounds; each round updates every sample once (mini-batches of learner.batch_size)."""
    next_state: str = "shuffled"
    """s' of sample i: shuffled (another sample's state) or same (s' = s, a revisit)."""
    algos: list[str] = field(default_factory=lambda: ["ddqn", "eddqn"])
    runs: str | None = None
    """A protocol root (recipes/paper_tables.py): start from its trained <algo>-<seed> models."""
    learner: LearnerConfig = field(default_factory=LearnerConfig)
    logger: LoggerSettings = field(default_factory=LoggerSettings)
    run: QValueRunSettings = field(default_factory=QValueRunSettings)

    def __post_init__(self) -> None:
        for key in ("samples", "rounds"):
            check_int(key, getattr(self, key), 1)
        if self.next_state not in NEXT_STATES:
            raise ValueError(f"next_state must be one of {', '.join(NEXT_STATES)}; got {self.next_state!r}")
        for algo in self.algos:
            check_algo(algo)


PRESETS = ("quick", "standard", "paper", "full")  # recipes/config/preset/


@dataclass(frozen=True)
class PresetSettings:
    """A `preset:` of recipes/config/preset/ (the protocol's seeds, training overrides and mission rules)."""

    name: str = MISSING
    seeds: list[int] = MISSING
    train_overrides: list[str] = field(default_factory=list)
    """Overrides of the main job for every training."""
    mission: MissionRules = field(default_factory=MissionRules)
    """How each test is flown (pipeline.evaluation.jobs.MissionRules)."""
    weather_draws: int = 0
    """Paired weather flights: F400 clear and under each weather with the same ε-draws, the model frozen."""
    weather_mode: str = "computer_vision"
    """The weather pairs' mode: multirotor | computer_vision."""

    def __post_init__(self) -> None:
        if self.name != MISSING and self.name not in PRESETS:
            raise ValueError(f"preset must be one of {', '.join(PRESETS)}; got {self.name!r}")
        if self.mission.mode not in MODES:
            raise ValueError(f"preset.mission.mode must be multirotor or computer_vision; got {self.mission.mode!r}")
        check_flight_budget("preset.mission.max_flight_time_s", self.mission.max_flight_time_s)
        check_int("weather_draws", self.weather_draws, 0)
        if self.weather_mode not in MODES:
            raise ValueError(f"weather_mode must be multirotor or computer_vision; got {self.weather_mode!r}")


@dataclass(frozen=True)
class TablesSettings:
    """recipes/config/paper_tables.yaml: the paper's evaluation with trained agents (recipes/paper_tables.py)."""

    preset: PresetSettings = field(default_factory=PresetSettings)
    algos: list[str] = field(default_factory=lambda: ["dqn", "ddqn", "drqn100", "drqn1000", "eddqn"])
    seeds: list[int] | None = None
    """None: the preset's seeds; e.g. seeds=[0] for one seed of every algorithm."""
    tests: list[str] = field(default_factory=lambda: list(TEST_SEQUENCE))
    root: str | None = None
    """The protocol's directory; None: runs/paper_tables-<preset> (a rerun continues it)."""
    tables_only: bool = False
    """Build the tables from what has finished, run nothing."""
    archive: str | None = None
    """A directory to keep the results in without the weights (pipeline/evaluation/archive.py), e.g. one that is
    committed: finished jobs are restored from it into the root before a run, every job is archived after it,
    and the tables are built there. None: the root only."""
    progress: bool = True
    """Print each job's state as it ends."""
    launcher: LauncherConfig = field(default_factory=LauncherConfig)
    """Where the jobs run (pipeline/evaluation/launchers.py, docs/distributed.md)."""


register("mission", MissionSettings)
register("trace_policy", TraceSettings)
register("q_value_decay", QValueDecaySettings)
register("paper_tables", TablesSettings)
