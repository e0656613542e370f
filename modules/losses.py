"""DQN*, DDQN* and EDDQN losses (Section "Learning Setting", Eqs. ddqn and eddqn): one loss, three targets.

All three are TorchRL's ``DQNLoss`` (MSE between ``Q(s, a)`` and a TD(0) target, hard target copies via
``HardUpdate``); a variant only sets the two class attributes that :class:`modules.q_targets.QTargetEstimator`
reads: who picks the next action (``double``) and the sign of the bootstrap (``bootstrap_sign``).
DRQN* uses :class:`DQNStarLoss` with a recurrent network (:class:`modules.drqn.DRQNet`) on
``[batch, time]`` slices.
"""

from __future__ import annotations

from typing import ClassVar

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey
from torch import nn
from torchrl.data import Categorical, TensorSpec
from torchrl.modules import QValueActor, set_recurrent_mode
from torchrl.objectives import DQNLoss, ValueEstimators

from modules.configs import LearnerConfig
from modules.drqn import is_recurrent
from modules.q_network import (
    CLUTTER_STRIPS,
    IMAGE_FEATURES,
    NUM_ACTIONS,
    ahead_head_of,
    branch_features,
    image_branch_of,
    training_mode,
)
from modules.q_targets import QTargetEstimator


class DQNStarLoss(DQNLoss):
    """DQN*: ``y = r + γ·max_a Q̂(s', a)``, the frozen target network's max (Section "Learning Setting").

    Args:
        q_network: a module writing ``"action_value"`` (:class:`DualBranchQNet` or :class:`DRQNet`). The loss
            wraps it in an unmasked ``QValueActor``: ``Q(s, a)`` of the stored action is read from the raw
            Q-values, so an invalid move taken without correction (computer-vision phase) is still fitted to
            its −0.75 / −1.5 reward instead of to a masked ``-inf``.

    Keyword Args:
        gamma: discount γ (`LearnerConfig.gamma`, 0.95).
        mask_next_action: the next-state argmax only considers the next state's valid moves.
        action_mask_key: where the valid moves are.
        action_spec: the env's action spec (``Categorical(4)`` by default).
        loss_function: ``"l2"`` (the paper's MSE), ``"l1"`` or ``"smooth_l1"``.
        clutter_weight: weight of the auxiliary clutter loss (0: none, the paper's): a linear head on branch I's
            10 features predicts the env's ``clutter`` (how far the camera sees free space in each of 10 vertical
            strips, `envs.core.clutter`), so that the features say "if the space in front of the drone is
            cluttered or non-cluttered", as the paper says they do, whether or not the returns teach it (an
            auxiliary task as in Mirowski et al. 2017's depth prediction). The head lives in the loss; a network
            without branch I, or a batch without ``clutter`` (synthetic states), leaves it unused.
        ahead_weight: weight of the camera's occupancy loss (``algo.camera_map``): binary cross-entropy of the
            network's wedge logits against the env's ``ahead_occupancy`` over its labelled cells (1 blocked, 0 free;
            -1 is no label). The head lives in the network (its prediction is a plane of m̂); a network without it
            leaves the weight unused.
        ahead_pos_weight: weight of a blocked cell against a free one in that cross-entropy (``pos_weight``).

    The Q-network runs with dropout on for ``Q(s, a)`` (as Keras' ``fit``) when the loss is in train mode,
    and with dropout off for the bootstrap (as Keras' ``predict``), whatever mode the shared policy left.
    """

    double: ClassVar[bool] = False
    """Pick the next action with the online network (double Q-learning) rather than the target network."""
    bootstrap_sign: ClassVar[float] = 1.0
    """+1: add the discounted bootstrap value; −1: subtract it (EDDQN)."""

    def __init__(
        self,
        q_network: TensorDictModuleBase,
        *,
        gamma: float = LearnerConfig.gamma,
        mask_next_action: bool = True,
        action_mask_key: NestedKey = "action_mask",
        action_spec: TensorSpec | None = None,
        loss_function: str = LearnerConfig.loss_function,
        clutter_weight: float = 0.0,
        ahead_weight: float = 0.0,
        ahead_pos_weight: float = LearnerConfig.ahead_pos_weight,
    ) -> None:
        action_spec = Categorical(NUM_ACTIONS) if action_spec is None else action_spec
        # double_dqn stays False: the estimator forms every target, DQNLoss's own double path is not used.
        super().__init__(
            QValueActor(q_network, spec=action_spec),
            loss_function=loss_function,
            delay_value=True,
            double_dqn=False,
            action_space=action_spec,
        )
        self.recurrent = is_recurrent(q_network)
        # In a tuple, so that the loss does not register branch I a second time (its state dict stays the same).
        self._image_branch = (image_branch_of(q_network),)
        # Without branch I (grid-only) there are no features to ask: the weight is unused.
        self.clutter_weight = float(clutter_weight) if self._image_branch[0] is not None else 0.0
        if self.clutter_weight > 0:
            self.clutter_head = nn.Linear(IMAGE_FEATURES, CLUTTER_STRIPS)
        self._ahead_head = (ahead_head_of(q_network),)  # in a tuple, as branch I above
        self.ahead_weight = float(ahead_weight) if self._ahead_head[0] is not None else 0.0
        self.ahead_pos_weight = float(ahead_pos_weight)
        self._estimator_kwargs = {
            "gamma": gamma,
            "next_action_mask_key": action_mask_key if mask_next_action else None,
        }
        self.make_value_estimator()

    def make_value_estimator(self, value_type: ValueEstimators | None = None, **hyperparams) -> DQNStarLoss:
        """(Re)build the TD(0) target estimator; ``hyperparams`` (e.g. ``gamma``) update the current ones."""
        if value_type not in (None, ValueEstimators.TD0):
            raise ValueError(f"{type(self).__name__} forms TD(0) targets only; got value_type={value_type}")
        self._estimator_kwargs.update(hyperparams)
        self._value_estimator = QTargetEstimator(
            value_network=self.value_network,
            double=self.double,
            bootstrap_sign=self.bootstrap_sign,
            action_value_key=self.tensor_keys.action_value,
            **self._estimator_kwargs,
        )
        self._forward_value_estimator_keys()
        return self

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        """MSE of ``Q(s_i, a_i)`` against ``y_i`` (Algorithm 1, "Calculate the loss"); writes ``td_error``."""
        if self.recurrent and tensordict.ndim < 2:
            raise ValueError(
                "DRQN* learns on [batch, time] slices; reshape the SliceSampler batch to "
                f"(num_slices, slice_len); got batch_size {tuple(tensordict.batch_size)}"
            )
        keys = tensordict.keys()
        clutter = self.clutter_weight > 0 and "clutter" in keys  # not in e.g. q_value_decay's synthetic states
        ahead = self.ahead_weight > 0 and "ahead_occupancy" in keys
        if not (clutter or ahead):
            with set_recurrent_mode(True), training_mode(self.value_network, self.training):
                return super().forward(tensordict)
        # The first pass of branch I inside DQNLoss.forward is Q(s_t) with the online weights, with grad: its
        # features (and the occupancy head's logits) are the ones the auxiliary losses read (no second pass).
        features: list[torch.Tensor] = []
        logits: list[torch.Tensor] = []
        hooks = [self._image_branch[0].register_forward_hook(
            lambda _m, _i, out: features.append(branch_features(out)) if not features else None)]
        if ahead:
            hooks.append(self._ahead_head[0].register_forward_hook(
                lambda _m, _i, out: logits.append(out) if not logits else None))
        try:
            with set_recurrent_mode(True), training_mode(self.value_network, self.training):
                out = super().forward(tensordict)
        finally:
            for hook in hooks:
                hook.remove()
        if clutter:
            predicted = self.clutter_head(features[0].float())
            target = tensordict["clutter"].reshape(predicted.shape).to(predicted.dtype)
            out["loss_clutter"] = nn.functional.mse_loss(predicted, target)
            out["loss"] = out["loss"] + self.clutter_weight * out["loss_clutter"]
        if ahead:
            predicted = logits[0].float()
            labels = tensordict["ahead_occupancy"].reshape(predicted.shape).to(predicted.dtype)
            labelled = labels >= 0
            bce = nn.functional.binary_cross_entropy_with_logits(
                predicted, labels.clamp(min=0), reduction="none",
                pos_weight=predicted.new_tensor(self.ahead_pos_weight))
            out["loss_ahead"] = (bce * labelled).sum() / labelled.sum().clamp(min=1)
            out["loss"] = out["loss"] + self.ahead_weight * out["loss_ahead"]
        return out


class DDQNStarLoss(DQNStarLoss):
    """DDQN* (Eq. ddqn): ``y = r + γ·Q̂(s', argmax_a Q(s', a))`` — van Hasselt et al.'s double DQN.

    The online network θ picks the next action and the frozen target network θ̂ evaluates it; θ̂ is only
    ever a copy of θ. The paper's sentence "in DDQN*, the target network θ̂ is in fact, optimised" is a
    slip: in double DQN (and in Algorithm 1) the gradient flows through θ only.
    """

    double = True


class EDDQNLoss(DDQNStarLoss):
    """EDDQN (Eq. eddqn, Section "Extended Double Deep Q-Network"): ``y = r − γ·Q̂(s', argmax_a Q(s', a))``.

    DDQN* with the bootstrap subtracted instead of added; terminal transitions are cut as usual
    (``y = r``). The fixed point of a self-loop with reward r is ``r / (1 + γ)`` instead of DDQN*'s
    ``r / (1 − γ)``, which is the "stabilised" Q-value decay of the paper's box plots.
    """

    bootstrap_sign = -1.0
