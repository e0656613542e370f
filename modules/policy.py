"""The acting policy of Algorithm 1: greedy Q-values → ε-greedy over the valid moves → action control.

The greedy argmax is taken over all four actions with ``greedy_masked=False``, as Algorithm 1
writes ``argmax_{a ∈ A}``: the model may then predict a move outside P_a ∪ P_r, which the env punishes
(computer-vision training, correction off) or the correction replaces (missions, correction on).
``greedy_masked=True`` (the training default, ``learner.greedy_masked``) hands the mask to TorchRL's
``QValueModule`` instead, so the argmax is over the valid moves only and the correction can never fire: an
unmasked greedy policy repeats a voided move (same state, same argmax) until an ε-draw, and early training
is then mostly wall-bumping.
"""

from __future__ import annotations

from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from tensordict.utils import NestedKey
from torchrl.data import Categorical, TensorSpec
from torchrl.modules import QValueActor

from modules.action_control import ActionControl
from modules.configs import LearnerConfig
from modules.exploration import ValidEGreedyModule
from modules.q_network import NUM_ACTIONS

DEFAULTS = LearnerConfig()  # the main job's ε and greedy rule, written once (modules/configs.py)


def make_policy(
    q_network: TensorDictModuleBase,
    *,
    epsilon: float = DEFAULTS.epsilon_train,
    correction: bool = False,
    greedy_masked: bool = DEFAULTS.greedy_masked,
    epsilon_start: float | None = None,
    anneal_frames: int = 0,
    epsilon_revisit: float | None = None,
    revisit_code: int | None = None,
    action_spec: TensorSpec | None = None,
    action_mask_key: NestedKey = "action_mask",
    target_distance_key: NestedKey = "target_distance",
) -> TensorDictSequential:
    """QValueActor(q_network) → ValidEGreedyModule(ε) → ActionControl(correction), in eval mode.

    Training: ``epsilon=0.1, correction=False``; missions: ``epsilon=0.05, correction=True`` (Table
    hyper-parameters, Section "Policy for action control"). Eval mode because the authors act with Keras'
    ``predict`` (no dropout); the losses set the mode they need per pass. Writes ``action``,
    ``explored`` and ``corrected`` (see :func:`modules.action_control.action_counts`). Like every TorchRL
    exploration module, the ε-draw only happens under ``ExplorationType.RANDOM`` (the default, and the
    collectors'); a mission that should keep ε = 0.05 must not run under ``DETERMINISTIC``. With
    ``anneal_frames`` ε starts at ``epsilon_start`` and reaches ``epsilon`` after that many acted frames.
    """
    action_spec = Categorical(NUM_ACTIONS) if action_spec is None else action_spec
    actor = QValueActor(q_network, spec=action_spec, action_mask_key=action_mask_key if greedy_masked else None)
    policy = TensorDictSequential(
        actor,
        ValidEGreedyModule(action_spec, epsilon, action_mask_key=action_mask_key, epsilon_start=epsilon_start,
                           anneal_frames=anneal_frames, epsilon_revisit=epsilon_revisit, revisit_code=revisit_code),
        ActionControl(correction, action_mask_key=action_mask_key, target_distance_key=target_distance_key),
    )
    return policy.eval()
