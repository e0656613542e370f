"""The typed settings of the agent, one dataclass per concept: `NetworkConfig` (the Q-network's shape, Table
network_structure and its departures) and `LearnerConfig` (Table hyper-parameters and Section "Experimental
Setup"). Each field's default is the setting that learns, its docstring names the paper's value where they
differ, and each range check lives with its field (`__post_init__`). Kept apart from the modules that use them,
so that the builders (modules/algorithms.py, modules/learner.py) import them without importing each other."""

from __future__ import annotations

from dataclasses import dataclass

IMAGE_ACTIVATIONS = ("relu", "prelu", "none")
"""The activation after branch I's last dense layer (10 units): ``relu`` is the table's; ``prelu`` and ``none``
(linear features) cannot be zero on every frame. In trained models with the table's ReLU all 10 units were zero
on every frame; what dies first is the third conv stage under one Adam rate of 1e-3
(`modules.LearnerConfig.image_lr_scale`; docs/results.md, "Does the camera matter?")."""

PRECISIONS = ("auto", "fp32", "bf16")
"""``auto``: bf16 where the device runs it natively (`modules.precision.resolve_precision`), else fp32."""

MAP_BRANCHES = ("conv", "dense")
"""Two readings of branch M: "preserves the original size through multiple convolutions and uses PReLU"
(the text, ``conv``: the default, it generalises) and a dense layer of 100 units (the table, ``dense``)."""


PAPER_NETWORK = dict(map_branch="dense", image_activation="relu", visit_plane=False, uav_readout=False,
                     distance_plane=False, camera_map=False, plan_prior=False)
"""Table network_structure as written, where the defaults differ: the dense map branch, branch I ending in ReLU,
no visit plane, no readout at the UAV's cell, no in-network distances, no camera map, no plan prior."""

PAPER_LEARNER = dict(buffer_size=800, target_update_interval=10, epsilon_start=0.1, epsilon_anneal_frames=0,
                     greedy_masked=False, image_lr_scale=1.0, clutter_weight=0.0)
"""Table hyper-parameters as written, where the defaults differ: N = 800, C = 10, a constant ε = 0.1, an argmax
over all four moves, one learning rate for the whole network, no auxiliary loss."""


@dataclass(frozen=True)
class NetworkConfig:
    """The Q-network's shape. The defaults are the main job's (`recipes/config/eddqn_forest.yaml`, checked equal in
    the tests); :meth:`paper` is the paper's table."""

    map_branch: str = "conv"
    """``conv``: size-preserving 3×3 convolutions over one plane per cell kind; ``dense``: Dense(100) on the codes."""
    image_branch: bool = True
    """Branch I on the camera frame; ``False`` is the map-only ablation (grid-only runs need no frame)."""
    image_activation: str = "none"
    """The activation of branch I's 10 output features (`IMAGE_ACTIVATIONS`): ``relu`` is the table's and dies in
    training (a map-only agent); ``none`` keeps them linear (a departure from the paper)."""
    visit_plane: bool = True
    """An extra input plane with how often each m̂ cell was entered (a departure from the paper: breaks loops)."""
    distance_plane: bool = True
    """An extra input plane with each m̂ cell's free-space distance to T_cell (moves through cells not known to be
    blocked: what `modules.free_space_planner` plans on), computed in the network from m̂ alone. A departure from
    the paper: it hands branch M the reachability that its two convolutions do not compute, so the network plans
    over its map (with `uav_readout`: F100 SPL 0.646 → 0.713 grid-only, 0.589 → 0.837 given the camera's wedge;
    docs/results.md, "A network that plans over its map")."""
    uav_readout: bool = True
    """Branch M also outputs the last conv layer's features at the UAV's own cell, beside its dense layer: the same
    local rule ("which neighbour leads on") read the same way wherever the UAV stands in m̂, where the dense layer
    must learn it once per position (a departure from the paper's table)."""
    move_readout: bool = False
    """With ``distance_plane``: branch M also outputs the distance plane at the four cells the moves lead to (forward,
    backward, left, right; off m̂ reads as unreachable), what the free-space planner compares to pick its move, so
    that the Q-head can weigh each move by it directly (a departure from the paper). Measured with the camera map
    and off: it does not make the network follow the plan (docs/results.md)."""
    plan_prior: bool = True
    """With ``distance_plane``: each move's Q-value is the return of flying the free-space plan from the cell it
    leads to (from the distance plane, the reward table and γ; `modules.plan_prior`) plus the Q-head's correction,
    scaled by ``plan_residual`` and starting at zero: the network starts as the planner over its map and its
    camera's predictions (a departure from the paper; implies the move readout's four features). With the camera
    map, 3 cells ahead and no correction: F100 SPL 0.846-0.858 on three seeds, against 0.724-0.811 without the
    prior (docs/results.md, "Q-values that follow the plan"). DRQN* has no prior (its yaml sets it false)."""
    plan_tie_break: bool = True
    """With ``plan_prior``: between moves the plan rates alike, the one off the route wins (the prior less
    `modules.plan_prior.ROUTE_TIE_BREAK` for a move onto the route, below the return of one move's distance), as
    the free-space planner breaks its ties. False: a tie goes to the lower action index, forward first. The default
    head (``learner.ahead_pos_weight=3``) predicts enough cells blocked to make ties that the UAV loops through
    without it (F100 0.615; with it 0.864, the same model); a head trained at weight 1 prefers the index rule
    (0.858 against 0.824; docs/results.md, "Ties in the plan")."""
    plan_residual: float = 0.0
    """With ``plan_prior``: the scale of the learned correction added to the plan's return. 0 (the default): no
    correction, the network is the planner over its map and its learned camera; the Q-loss then trains no weight
    (the camera's occupancy loss trains branch I), so DQN*, DDQN* and EDDQN fly alike: set 1 (or ``plan_prior``
    false) to compare the Q-learning variants. 1: the correction at the Q-head's own scale, fitted on the training
    maps; it costs missions SPL (F100 0.739 against 0.858 on the same seed, docs/results.md)."""
    value_iterations: int = 0
    """A learned planner in branch M (0: none): a value-iteration module (Tamar et al. 2016) over m̂'s planes, a
    reward map from two convolutions, then this many 3×3 Bellman backups with shared weights, its Q channels read at
    the UAV's cell beside the other features. The learned alternative to ``distance_plane`` (a departure from the
    paper, which names "multiple size-preserving convolutions" but no iteration)."""
    camera_map: bool = True
    """Branch I also predicts the occupancy of the camera's view wedge (1-5 cells ahead of the UAV, the env's
    ``ahead_occupancy``), trained against the world beside the Q-loss (``learner.ahead_weight``), and the prediction
    enters m̂ as a plane branch M reads; with ``distance_plane`` the cells predicted blocked also count as blocked in
    the distances. A departure from the paper: the camera writes what it sees into the map (with the plan prior and
    the default head, the camera is worth +0.09 of F100 SPL against a grey frame). Unused without branch I."""
    camera_head: str = "dense"
    """What the camera's occupancy head reads: ``dense``, branch I's 256 features after its first dense layer, or
    ``conv``, its last conv stage flattened (where in the frame things are, before the dense layer mixes it)."""
    camera_detour: int | None = 4
    """With ``camera_map`` and ``distance_plane``: the extra moves the distances charge for entering a cell the camera
    predicts blocked (p >= 0.5), so that a route goes round what the camera sees unless no other way is this much
    shorter; a wrong prediction can then never wall T_cell off (None: such a cell is impassable, the first rule,
    which looped in unseen forest: docs/results.md)."""
    camera_reach: int = 3
    """With ``camera_map``: how many cells ahead of the UAV (1-5) the camera's predictions enter m̂'s camera plane and
    distances; the head still learns all five. Its far predictions are the least precise (0.65-0.72 at 5 ahead): a
    planner over the nearest three flies F100 0.844-0.902 over every head tested, over all five 0.711-0.846
    (docs/results.md)."""
    sensed_free: bool = True
    """With ``camera_map`` and ``distance_plane``: a cell the proximity sensor found free (beside the UAV's route or
    its cell, asked on arrival: ``env.sense_neighbours``) stays free in the distances whatever the camera predicts,
    so that a guess the sensor has already answered cannot bend the route, and a flickering prediction beside the
    UAV cannot send it back and forth. False: the camera's prediction counts on every available cell (the rule of
    runs saved before; needed with ``env.sense_neighbours=false``, where no neighbour is asked)."""
    map_convs: tuple[int, ...] = (32, 64)
    """Output channels of the conv branch's 3×3 'same' convolutions, one entry per layer ("multiple convolutions":
    the paper gives no number). Two layers see 5 × 5 cells around each cell; n layers see (2n + 1)²."""

    @classmethod
    def paper(cls, **changes) -> NetworkConfig:
        """Table network_structure as written (`PAPER_NETWORK`, `settings=paper`'s `algo:` node)."""
        return cls(**{**PAPER_NETWORK, **changes})

    def __post_init__(self) -> None:
        if self.map_branch not in MAP_BRANCHES:
            raise ValueError(f"algo.map_branch must be one of {', '.join(MAP_BRANCHES)}; got {self.map_branch!r}")
        if self.image_activation not in IMAGE_ACTIVATIONS:
            raise ValueError(f"algo.image_activation must be one of {', '.join(IMAGE_ACTIVATIONS)}; "
                             f"got {self.image_activation!r}")
        for name in ("image_branch", "visit_plane", "distance_plane", "uav_readout", "camera_map", "move_readout",
                     "plan_prior", "plan_tie_break", "sensed_free"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"algo.{name} must be true or false; got {getattr(self, name)!r}")
        convs = tuple(self.map_convs) if isinstance(self.map_convs, (list, tuple)) else None
        if not convs or not all(isinstance(c, int) and not isinstance(c, bool) and c > 0 for c in convs):
            raise ValueError("algo.map_convs must be a non-empty list of positive channel counts; "
                             f"got {self.map_convs!r}")
        object.__setattr__(self, "map_convs", convs)  # a YAML list becomes the tuple the dataclass compares by
        if self.move_readout and not self.distance_plane:
            raise ValueError("algo.move_readout reads the distance plane: it needs algo.distance_plane=true")
        if self.plan_prior and not self.distance_plane:
            raise ValueError("algo.plan_prior plans over the distance plane: it needs algo.distance_plane=true "
                             "(or algo.plan_prior=false too)")
        if self.camera_head not in ("dense", "conv"):
            raise ValueError(f"algo.camera_head must be one of dense, conv; got {self.camera_head!r}")
        if self.camera_detour is not None and (isinstance(self.camera_detour, bool) or not isinstance(
                self.camera_detour, int) or not 1 <= self.camera_detour <= 30):
            raise ValueError(f"algo.camera_detour must be an int in [1, 30] or null; got {self.camera_detour!r}")
        if isinstance(self.plan_residual, bool) or not isinstance(self.plan_residual, (int, float)) or not (
                0.0 <= self.plan_residual <= 1.0):
            raise ValueError(f"algo.plan_residual must be a number in [0, 1]; got {self.plan_residual!r}")
        if isinstance(self.camera_reach, bool) or not isinstance(self.camera_reach, int) or not (
                1 <= self.camera_reach <= 5):
            raise ValueError(f"algo.camera_reach must be an int in [1, 5] (cells ahead); got {self.camera_reach!r}")
        if isinstance(self.value_iterations, bool) or not isinstance(self.value_iterations, int) or not (
                0 <= self.value_iterations <= 100):
            raise ValueError(f"algo.value_iterations must be an int in [0, 100]; got {self.value_iterations!r}")

    def in_keys(self) -> tuple[str, ...]:
        """The TensorDict keys the network reads, in its forward's order."""
        return (("image",) if self.image_branch else ()) + ("decision_map",) + (("visits",) if self.visit_plane else ())


LOSS_FUNCTIONS = ("l2", "l1", "smooth_l1")  # TorchRL's value losses
WEIGHT_AVERAGES = (None, "ema", "swa")  # LearnerConfig.weight_average


@dataclass(frozen=True)
class LearnerConfig:
    """Learning and exploration settings. The defaults are the settings that learn (docs/results.md); where one
    differs from Table hyper-parameters its line names the paper's value, and :meth:`paper` returns them all."""

    gamma: float = 0.95
    """Discount factor γ."""
    lr: float = 1e-3
    """Adam learning rate."""
    lr_final: float | None = None
    """Adam's learning rate after ``lr_decay_frames`` training frames, reached linearly from ``lr`` and kept after
    (``None``: ``lr`` throughout, the paper). A departure from the paper, off by default: a constant rate leaves the
    last checkpoint one draw of a policy that keeps moving (docs/results.md)."""
    lr_decay_frames: int = 30_000
    """Training frames over which the learning rate goes from ``lr`` to ``lr_final``."""
    betas: tuple[float, float] = (0.9, 0.999)
    """Adam (β1, β2), "the default parameters following those provided in the original papers"."""
    ahead_weight: float = 1.0
    """Weight of the camera's occupancy loss (binary cross-entropy of ``algo.camera_map``'s prediction against the
    env's ``ahead_occupancy``, over the wedge's labelled cells). Unused without ``algo.camera_map`` and branch I."""
    ahead_pos_weight: float = 3.0
    """Weight of a blocked cell against a free one in that loss (BCE's ``pos_weight``): about a quarter of the
    labelled wedge cells are blocked, so at 1 the head says "free" where unsure and misses obstacles (recall
    0.24-0.55 at 1 ahead to 5, docs/results.md). At 3, with ``algo.plan_tie_break``, the main job's camera is worth
    +0.09 of F100 SPL (F100 0.86 on three seeds; at 1: +0.03, 0.85). Unused without ``algo.camera_map``."""
    clutter_weight: float = 1.0
    """Weight of the auxiliary loss that asks branch I's features for the env's ``clutter`` (free depth per strip
    of the frame; `modules.losses.DQNStarLoss`); 0: none, the paper's. A departure from the paper: with it the
    trained models' routes get longer when their camera is turned off (docs/results.md, "Does the camera
    matter?"). Unused by a network without branch I (grid-only runs)."""
    image_lr_scale: float = 0.1
    """Branch I's learning rate as a share of ``lr`` (1: one rate for the whole network, the paper's). Adam moves
    every weight by ~lr per update whatever its gradient, and branch I's gradients are tiny while the map alone
    explains the returns: at lr 1e-3 its third conv stage is 100 % zeros within 50 updates and never recovers
    (docs/results.md, "Does the camera matter?"). A departure from the paper."""
    batch_size: int = 32
    """Mini-batch size (for DRQN*: transitions per batch, i.e. num_slices · sequence_length)."""
    buffer_size: int = 20_000
    """Replay memory size N (the paper: 800, about 30 decision maps: the replay then forgets all but the last few)."""
    target_update_interval: int = 100
    """C: θ̂ is a hard copy of θ every C updates (Algorithm 1, last line; the paper: 10)."""
    epsilon_train: float = 0.1
    """ε while training (computer-vision mode)."""
    epsilon_mission: float = 0.05
    """ε in missions (multirotor mode), "reduced exploration rate"."""
    epsilon_start: float = 1.0
    """ε at the first training frame, annealed linearly to ``epsilon_train`` (the paper: a constant 0.1)."""
    epsilon_anneal_frames: int = 10_000
    """Training frames over which ε goes from ``epsilon_start`` to ``epsilon_train``; 0 keeps ε constant."""
    epsilon_revisit: float | None = None
    """ε in training steps that follow a revisit (``None``: ``epsilon_train`` there too, the paper). A departure
    from the paper, off by default: a rocking greedy policy then tries the other ways out of a dead end."""
    greedy_masked: bool = True
    """The greedy action is the best *valid* move (the paper: argmax over all four, invalid ones punished)."""
    mask_next_action: bool = True
    """The next-state argmax of the TD target only considers the next state's valid moves."""
    prioritized: bool = False
    """Prioritised replay (Schaul et al. 2016, proportional): transitions drawn in proportion to their last TD error
    and their loss weighted back by importance weights (``pipeline.training.prioritized_replay``). A departure from
    the paper's uniform replay, off by default."""
    priority_alpha: float = 0.3
    """With ``prioritized``: the exponent of TorchRL's priority, the *squared* TD error (0.3: ``|δ| ** 0.6``, as
    Schaul et al.; 0: uniform)."""
    priority_beta: float = 0.4
    """With ``prioritized``: the importance-weight exponent at the first frame, annealed linearly to 1 over
    ``priority_beta_frames`` (Schaul et al.: 0.4 → 1)."""
    priority_beta_frames: int = 30_000
    """Training frames over which the importance-weight exponent goes from ``priority_beta`` to 1."""
    n_steps: int = 1
    """n-step TD targets (TorchRL's ``MultiStepTransform`` on the replay): rewards over n steps, then γ^n·v(s_{t+n})
    (1: TD(0), the paper's)."""
    sequence_length: int = 8
    """DRQN* slice length sampled from the replay memory; not given in the paper."""
    loss_function: str = "l2"
    """Value loss; the paper minimises the MSE."""
    precision: str = "auto"
    """Network passes of the update: ``auto`` (bf16 where the device runs it natively), ``fp32`` or ``bf16``."""
    weight_average: str | None = None
    """The weights a training run ends with: ``None`` the last update's (the paper); ``"ema"`` an exponential moving
    average of θ over the updates (``ema_decay``); ``"swa"`` the plain mean of θ over the updates from
    ``average_start_frames`` on (torch's ``AveragedModel``, Izmailov et al. 2018). A departure from the paper, off by
    default: the last update's weights are one draw of a policy that keeps moving (docs/results.md)."""
    average_start_frames: int = 0
    """Training frames collected before the average takes its first update."""
    ema_decay: float = 0.998
    """With ``weight_average="ema"``: the old average's share at each update (a horizon of ~1/(1 − decay) updates)."""

    def priority_beta_at(self, frames: int) -> float:
        """The importance-weight exponent once ``frames`` training frames have been collected (``priority_beta``)."""
        return _linear(self.priority_beta, 1.0, frames, self.priority_beta_frames)

    def lr_at(self, frames: int) -> float:
        """The learning rate once ``frames`` training frames have been collected (see ``lr_final``)."""
        return self.lr if self.lr_final is None else _linear(self.lr, self.lr_final, frames, self.lr_decay_frames)

    @classmethod
    def paper(cls, **changes) -> LearnerConfig:
        """Table hyper-parameters as written (`PAPER_LEARNER`, `settings=paper`'s `learner:` node)."""
        return cls(**{**PAPER_LEARNER, **changes})

    def __post_init__(self) -> None:
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1]; got {self.gamma}")
        for name in ("epsilon_train", "epsilon_mission", "epsilon_start", "priority_alpha", "priority_beta"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be in [0, 1]; got {value}")
        if self.epsilon_revisit is not None and not self.epsilon_train <= self.epsilon_revisit <= 1.0:
            raise ValueError(f"epsilon_revisit must be in [epsilon_train ({self.epsilon_train}), 1] or null; "
                             f"got {self.epsilon_revisit}")
        for name, minimum in (("epsilon_anneal_frames", 0), ("lr_decay_frames", 1), ("average_start_frames", 0),
                              ("priority_beta_frames", 1)):
            value = getattr(self, name)  # frame counts: ints (a bool is no count)
            if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
                raise ValueError(f"{name} must be an int >= {minimum}; got {value!r}")
        for name in ("greedy_masked", "prioritized"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be true or false; got {getattr(self, name)!r}")
        for name in ("batch_size", "buffer_size", "target_update_interval", "sequence_length", "n_steps"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be a positive integer; got {getattr(self, name)}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"learner.precision must be one of {', '.join(PRECISIONS)}; got {self.precision!r}")
        if not self.lr > 0:  # Adam's own check says "Invalid learning rate" without naming the key
            raise ValueError(f"lr must be a positive number; got {self.lr!r}")
        for name in ("clutter_weight", "ahead_weight"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
                raise ValueError(f"{name} must be a number >= 0; got {value!r}")
        if isinstance(self.ahead_pos_weight, bool) or not self.ahead_pos_weight > 0:
            raise ValueError(f"ahead_pos_weight must be a number > 0; got {self.ahead_pos_weight!r}")
        if isinstance(self.image_lr_scale, bool) or not 0 < self.image_lr_scale <= 1:
            raise ValueError(f"image_lr_scale must be in (0, 1]; got {self.image_lr_scale!r}")
        if self.weight_average not in WEIGHT_AVERAGES:
            raise ValueError(f"weight_average must be null (the last update's weights), ema or swa; "
                             f"got {self.weight_average!r}")
        if not 0.0 < self.ema_decay < 1.0:
            raise ValueError(f"ema_decay must be in (0, 1); got {self.ema_decay!r}")
        if self.lr_final is not None and not 0 < self.lr_final <= self.lr:
            raise ValueError(f"lr_final must be in (0, lr ({self.lr})] or null; got {self.lr_final!r}")
        if len(self.betas) != 2 or not all(0.0 <= b < 1.0 for b in self.betas):
            raise ValueError(f"betas must be two numbers in [0, 1); got {list(self.betas)!r}")
        if self.loss_function not in LOSS_FUNCTIONS:
            raise ValueError(f"loss_function must be one of {', '.join(LOSS_FUNCTIONS)}; got {self.loss_function!r}")


def _linear(start: float, end: float, frames: int, over: int) -> float:
    """From ``start`` at frame 0 to ``end`` at frame ``over``, then ``end``."""
    return start + (end - start) * min(frames / over, 1.0)
