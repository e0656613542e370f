"""The bootstrap value of the TD targets of DQN*, DDQN* and EDDQN: one TD(0) estimator, three settings.

Every target here is TorchRL's TD(0) return ``y = r + γ·(1 − terminated)·v(s')``
(``TD0Estimator.value_estimate``); the algorithms differ only in the bootstrap value ``v(s')``, which is
the seam this module overrides (``ValueEstimatorBase._next_value``):

- DQN* (Section "Learning Setting", first TD formula): ``v = max_a Q̂(s', a)``.
- DDQN* (Eq. ddqn): ``v = Q̂(s', argmax_a Q(s', a))`` — the online network picks, the target evaluates.
- EDDQN (Eq. eddqn): ``v = −Q̂(s', argmax_a Q(s', a))`` — "instead of adding the reward, we subtract it".

The paper writes ``α`` for the discount inside Eqs. (ddqn) and (eddqn); the hyper-parameter table's
``γ = 0.95`` is meant. The next-state argmax optionally respects the next state's ``action_mask``
(invalid moves are voided, Section "Policy for action control"); the chosen value is read from the raw,
unmasked Q-values, so a terminal state whose mask is empty still gives a finite value that
``(1 − terminated)`` cuts.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey
from torchrl.envs.utils import step_mdp
from torchrl.objectives.value import TD0Estimator

from modules.drqn import is_recurrent
from modules.q_network import training_mode


class QTargetEstimator(TD0Estimator):
    """TD(0) target whose bootstrap value follows DQN*, DDQN* or EDDQN (see the module docstring).

    Keyword Args:
        gamma: discount factor γ (hyper-parameter table: 0.95).
        value_network: the Q-network (writes ``action_value_key``); its own parameters are the online ones,
            ``target_params`` passed by the loss are the frozen copy θ̂.
        double: pick the next action with the online network (DDQN*, EDDQN) instead of the target (DQN*).
        bootstrap_sign: ``+1`` adds the bootstrap (DQN*, DDQN*), ``−1`` subtracts it (EDDQN, Eq. eddqn).
        action_value_key: where the network writes the Q-values.
        next_action_mask_key: mask for the next-state argmax, or ``None`` for an argmax over all actions.
    """

    def __init__(
        self,
        *,
        gamma: float,
        value_network: TensorDictModuleBase,
        double: bool,
        bootstrap_sign: float = 1.0,
        action_value_key: NestedKey = "action_value",
        next_action_mask_key: NestedKey | None = "action_mask",
        **kwargs,
    ) -> None:
        super().__init__(gamma=gamma, value_network=value_network, **kwargs)
        if bootstrap_sign not in (1.0, -1.0):
            raise ValueError(f"bootstrap_sign must be 1.0 or -1.0; got {bootstrap_sign}")
        self.double = double
        self.bootstrap_sign = bootstrap_sign
        self.action_value_key = action_value_key
        self.next_action_mask_key = next_action_mask_key
        self.recurrent = is_recurrent(value_network)

    def _next_value(
        self, tensordict: TensorDictBase, target_params: TensorDictBase | None, kwargs: dict
    ) -> torch.Tensor:
        with torch.no_grad(), training_mode(self.value_network, False):
            next_td = self._next_inputs(tensordict)
            target_q = self._action_values(next_td.clone(False), target_params)
            chooser_q = self._action_values(next_td, None) if self.double else target_q
            if self.next_action_mask_key is not None:
                mask = next_td.get(self.next_action_mask_key)
                if self.recurrent:
                    mask = mask[..., 1:, :]
                chooser_q = chooser_q.masked_fill(~mask, float("-inf"))
            next_action = chooser_q.argmax(-1, keepdim=True)
            return self.bootstrap_sign * target_q.gather(-1, next_action)

    def _action_values(self, td: TensorDictBase, params: TensorDictBase | None) -> torch.Tensor:
        if params is None:
            action_value = self.value_network(td).get(self.action_value_key)
        else:
            with params.to_module(self.value_network, preserve_module_state=False):
                action_value = self.value_network(td).get(self.action_value_key)
        # A recurrent pass ran over [s_0, s'_0 … s'_{T-1}]; drop the leading s_0 (see _next_inputs).
        return action_value[..., 1:, :] if self.recurrent else action_value

    def _next_inputs(self, tensordict: TensorDictBase) -> TensorDictBase:
        """The next states s'; for DRQN* the slice [s_0, s'_0, …, s'_{T-1}] starting from s_0's stored state.

        The loss's first pass overwrote ``("next", recurrent_state_*)`` with the LSTM's padded output, so
        the stored hidden state of s'_0 is gone; running the LSTM from s_0's stored state (as the first
        pass did) through the next observations rebuilds it exactly.
        """
        next_td = step_mdp(tensordict, keep_other=False)
        if not self.recurrent:
            return next_td
        keys = list(self.value_network.in_keys)
        if self.next_action_mask_key is not None:
            keys.append(self.next_action_mask_key)
        return torch.cat([tensordict[..., :1].select(*keys), next_td.select(*keys)], dim=-1)
