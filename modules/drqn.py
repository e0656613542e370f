"""DRQN*: the dual-branch network with an LSTM after the concatenation (Table drqn_structure).

Built on TorchRL's ``LSTMModule``: one step at a time while acting (the hidden state travels through the
TensorDict as ``recurrent_state_h`` / ``recurrent_state_c`` and is zeroed where ``is_init`` is set), whole
``[batch, time]`` slices under ``torchrl.modules.set_recurrent_mode(True)`` while learning (the losses
enter that mode themselves). The env needs ``InitTracker`` and the primer from
:meth:`DRQNet.make_tensordict_primer`; sequences come from a ``SliceSampler`` ("sequential episodes from
random positions within the memory replay", Section "Experimental Setup").

Deviations from the table, both forced by ``torch.nn.LSTM``: the cell keeps its ``tanh`` activations
(the table's "Relu" for the LSTM row would be Keras' ``activation='relu'``, which ``nn.LSTM`` does not
offer), and ``nn.LSTM`` has two bias vectors per gate where Keras has one (+4·hidden parameters).
"""

from __future__ import annotations

from collections.abc import Sequence

from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.envs.transforms import TensorDictPrimer
from torchrl.modules import GRUModule, LSTMModule

from modules.q_network import NUM_ACTIONS, DualBranchEncoder, NetworkConfig


class DRQNet(TensorDictSequential):
    """DRQN* (Table drqn_structure): encoder (time-distributed) → LSTM(hidden_size) → dense to 4 Q-values.

    Writes ``"action_value"`` like :class:`modules.q_network.DualBranchQNet`, plus the LSTM's
    ``("next", "recurrent_state_h")`` / ``("next", "recurrent_state_c")`` so that the collector's
    ``step_mdp`` carries the hidden state to the next step.
    """

    def __init__(
        self,
        hidden_size: int = 100,
        in_keys: Sequence[str] | None = None,
        out_key: str = "action_value",
        *,
        image_size: int = 84,
        dropout: float = 0.5,
        num_actions: int = NUM_ACTIONS,
        network: NetworkConfig | None = None,
    ) -> None:
        network = NetworkConfig(plan_prior=False, camera_map=False) if network is None else network  # its yaml's
        if network.plan_prior:
            raise ValueError("algo.plan_prior is for the feed-forward networks (dqn, ddqn, eddqn): DRQN*'s Q-head "
                             "reads the LSTM, not the move readout")
        in_keys = network.in_keys() if in_keys is None else tuple(in_keys)
        encoder_net = DualBranchEncoder(image_size, dropout, network)
        encoder = TensorDictModule(encoder_net, in_keys=list(in_keys), out_keys=["features"])
        lstm = LSTMModule(
            input_size=encoder_net.out_features,
            hidden_size=hidden_size,
            in_keys=["features", "recurrent_state_h", "recurrent_state_c"],
            out_keys=["lstm_features", ("next", "recurrent_state_h"), ("next", "recurrent_state_c")],
        )
        head = TensorDictModule(nn.Linear(hidden_size, num_actions), ["lstm_features"], [out_key])
        super().__init__(encoder, lstm, head)

    @property
    def lstm(self) -> LSTMModule:
        return self.module[1]

    def make_tensordict_primer(self) -> TensorDictPrimer:
        """The env transform that registers (and zeroes at reset) the recurrent states; add InitTracker."""
        return self.lstm.make_tensordict_primer()


def is_recurrent(module: nn.Module) -> bool:
    """Whether ``module`` holds a TorchRL recurrent block (DRQN*), which learns on [batch, time] slices."""
    return any(isinstance(m, (LSTMModule, GRUModule)) for m in module.modules())
