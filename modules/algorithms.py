"""The algorithm names of the paper's comparison and the builders that turn a name into a network and a loss.

``algo`` is one of ``eddqn | ddqn | dqn | drqn100 | drqn1000``; `ALGORITHMS` is the one registry of what each
implies (its loss, recurrent or not, DRQN*'s hidden units), and this is the only place that branches on it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from tensordict.nn import TensorDictModuleBase
from torchrl.data import TensorSpec

from modules.configs import LearnerConfig, NetworkConfig
from modules.drqn import DRQNet
from modules.losses import DDQNStarLoss, DQNStarLoss, EDDQNLoss
from modules.plan_prior import PlanReturn
from modules.q_network import DualBranchQNet


@dataclass(frozen=True)
class Algorithm:
    """One algorithm of the paper's comparison: its TD target (the loss class) and, for DRQN*, the LSTM's hidden
    units ("Training and tests were performed using 100 and 1000 hiding states")."""

    loss: type[DQNStarLoss]
    hidden: int | None = None  # DRQN*'s LSTM units; None: the feed-forward dual-branch network

    @property
    def recurrent(self) -> bool:
        return self.hidden is not None


ALGORITHMS: dict[str, Algorithm] = {
    "eddqn": Algorithm(EDDQNLoss),
    "ddqn": Algorithm(DDQNStarLoss),
    "dqn": Algorithm(DQNStarLoss),
    # DRQN (Hausknecht & Stone) bootstraps like DQN: the target network's max.
    "drqn100": Algorithm(DQNStarLoss, hidden=100),
    "drqn1000": Algorithm(DQNStarLoss, hidden=1000),
}
ALGOS: tuple[str, ...] = tuple(ALGORITHMS)
"""EDDQN and the baselines DDQN*, DQN*, DRQN*100, DRQN*1000 (Table training_forest)."""


def recurrent_algo(algo: str) -> bool:
    """Whether ``algo`` learns with a recurrent network (DRQN*100, DRQN*1000): the env then needs the network's
    primer and the replay hands out slices (Section "Experimental Setup"). The algorithm implies it; it is no
    setting of its own."""
    return ALGORITHMS[check_algo(algo)].recurrent


def check_algo(algo: str) -> str:
    """Return ``algo`` if it names one of :data:`ALGOS`, else raise a one-line ValueError."""
    if algo not in ALGORITHMS:
        raise ValueError(f"algo must be one of {', '.join(ALGOS)}; got {algo!r}")
    return algo


def make_q_network(
    algo: str, *, in_keys: Sequence[str] | None = None, image_size: int = 84, network: NetworkConfig | None = None,
    plan_return: PlanReturn | None = None,
) -> DualBranchQNet | DRQNet:
    """The network of ``algo``: :class:`DRQNet` for drqn100/drqn1000, :class:`DualBranchQNet` otherwise, shaped
    by ``network`` (map branch, image branch, visit plane; the defaults of :class:`NetworkConfig`). ``plan_return``:
    with ``network.plan_prior``, the return of the plan from the run's γ and rewards (default: the defaults')."""
    spec = ALGORITHMS[check_algo(algo)]
    if spec.recurrent:
        return DRQNet(spec.hidden, in_keys, image_size=image_size, network=network)
    return DualBranchQNet(in_keys, image_size=image_size, network=network, plan_return=plan_return)


def make_loss(
    algo: str,
    q_network: TensorDictModuleBase | None = None,
    *,
    config: LearnerConfig | None = None,
    action_spec: TensorSpec | None = None,
) -> DQNStarLoss:
    """The loss of ``algo`` on ``q_network`` (built by :func:`make_q_network` when not given)."""
    check_algo(algo)
    config = LearnerConfig() if config is None else config
    if q_network is None:
        q_network = make_q_network(algo)
    return ALGORITHMS[algo].loss(
        q_network,
        gamma=config.gamma,
        mask_next_action=config.mask_next_action,
        action_spec=action_spec,
        loss_function=config.loss_function,
        clutter_weight=config.clutter_weight,
        ahead_weight=config.ahead_weight,
        ahead_pos_weight=config.ahead_pos_weight,
    )
