"""The algorithm names of the paper's comparison and the builders that turn a name into a network and a loss.

``algo`` is one of ``eddqn | ddqn | dqn | drqn100 | drqn1000``; this is the only place that branches on it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from tensordict.nn import TensorDictModuleBase
from torchrl.data import TensorSpec

from modules.drqn import DRQNet
from modules.losses import DDQNStarLoss, DQNStarLoss, EDDQNLoss
from modules.q_network import DualBranchQNet, NetworkConfig

if TYPE_CHECKING:
    from modules.learner import LearnerConfig

LOSSES: dict[str, type[DQNStarLoss]] = {
    "eddqn": EDDQNLoss,
    "ddqn": DDQNStarLoss,
    "dqn": DQNStarLoss,
    # DRQN (Hausknecht & Stone) bootstraps like DQN: the target network's max.
    "drqn100": DQNStarLoss,
    "drqn1000": DQNStarLoss,
}
ALGOS: tuple[str, ...] = tuple(LOSSES)
"""EDDQN and the baselines DDQN*, DQN*, DRQN*100, DRQN*1000 (Table training_forest)."""

DRQN_HIDDEN = {"drqn100": 100, "drqn1000": 1000}
"""DRQN*100 and DRQN*1000: "Training and tests were performed using 100 and 1000 hiding states"."""


def recurrent_algo(algo: str) -> bool:
    """Whether ``algo`` learns with a recurrent network (DRQN*100, DRQN*1000): the env then needs the network's
    primer and the replay hands out slices (Section "Experimental Setup"). The algorithm implies it; it is no
    setting of its own."""
    return check_algo(algo) in DRQN_HIDDEN


def check_algo(algo: str) -> str:
    """Return ``algo`` if it names one of :data:`ALGOS`, else raise a one-line ValueError."""
    if algo not in LOSSES:
        raise ValueError(f"algo must be one of {', '.join(ALGOS)}; got {algo!r}")
    return algo


def make_q_network(
    algo: str, *, in_keys: Sequence[str] | None = None, image_size: int = 84, network: NetworkConfig | None = None
) -> DualBranchQNet | DRQNet:
    """The network of ``algo``: :class:`DRQNet` for drqn100/drqn1000, :class:`DualBranchQNet` otherwise, shaped
    by ``network`` (map branch, image branch, visit plane; the defaults of :class:`NetworkConfig`)."""
    check_algo(algo)
    if algo in DRQN_HIDDEN:
        return DRQNet(DRQN_HIDDEN[algo], in_keys, image_size=image_size, network=network)
    return DualBranchQNet(in_keys, image_size=image_size, network=network)


def make_loss(
    algo: str,
    q_network: TensorDictModuleBase | None = None,
    *,
    config: LearnerConfig | None = None,
    action_spec: TensorSpec | None = None,
) -> DQNStarLoss:
    """The loss of ``algo`` on ``q_network`` (built by :func:`make_q_network` when not given)."""
    check_algo(algo)
    if config is None:
        from modules.learner import LearnerConfig  # modules.learner builds on this module

        config = LearnerConfig()
    if q_network is None:
        q_network = make_q_network(algo)
    return LOSSES[algo](
        q_network,
        gamma=config.gamma,
        mask_next_action=config.mask_next_action,
        action_spec=action_spec,
        loss_function=config.loss_function,
        clutter_weight=config.clutter_weight,
    )
