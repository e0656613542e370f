"""Does the camera reach the decision? The image branch's liveness and its effect on the Q-values of a batch.

A dual-state network can learn to ignore one of its inputs: branch I's last ReLU dies, or its features stop
varying, and the agent is a map-only agent that pays for rendering (docs/results.md, "Does the camera matter?").
`image_effect` measures it on any batch of states the network reads (a replay sample in training, the states of a
greedy evaluation afterwards): how many of branch I's outputs are zero, and how much the Q-values and the greedy
valid move change when each state's frame is replaced by another one (another state's frame, a blank frame).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from tensordict import TensorDictBase
from torchrl.modules import set_recurrent_mode

from modules.q_network import branch_features, image_branch_of, training_mode

REPLACEMENTS = ("foreign", "blank")
"""What a state's frame is replaced by: ``foreign`` another state's frame of the same batch (rolled by one),
``blank`` a constant mid-grey frame (0 in [-1, 1])."""


@dataclass(frozen=True)
class ImageEffect:
    """Branch I's liveness and its effect on the decision over one batch of states."""

    states: int
    zero_share: float  # share of branch I's outputs that are exactly 0
    dead_units: int  # of branch I's outputs, how many are 0 on every state of the batch
    q_spread: float  # mean over states of max - min Q among the valid moves: the scale ΔQ is read against
    mean_abs_dq: float  # mean |ΔQ| over states and moves when each state's frame is replaced
    action_changed: float  # share of states whose greedy valid move changes with the replaced frame

    @property
    def dq_over_spread(self) -> float:
        return self.mean_abs_dq / self.q_spread if self.q_spread > 0 else 0.0

    def to_dict(self) -> dict:
        return {**asdict(self), "dq_over_spread": round(self.dq_over_spread, 6)}


def _replaced(images: torch.Tensor, replacement: str) -> torch.Tensor:
    if replacement == "foreign":
        return images.roll(1, dims=0)
    if replacement == "blank":
        return torch.zeros_like(images)
    raise ValueError(f"replacement must be one of {', '.join(REPLACEMENTS)}; got {replacement!r}")


def _greedy(q: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
    return (q if mask is None else q.masked_fill(~mask, float("-inf"))).argmax(-1)


@torch.no_grad()
def _passes(q_net: torch.nn.Module, states: TensorDictBase, replacement: str,
            images: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Q with the states' own frames, Q with the replaced frames (fp32, dropout off) and branch I's outputs."""
    features: list[torch.Tensor] = []
    hook = image_branch_of(q_net).register_forward_hook(
        lambda _m, _i, out: features.append(branch_features(out).detach()))
    try:
        # fp32 throughout (a bf16 replay's frames widen exactly); DRQN* reads [N, T] slices as sequences.
        states = states.select(*[k for k in ("image", "decision_map", "visits", "action_mask", "is_init",
                                             "recurrent_state_h", "recurrent_state_c") if k in states.keys()])
        states = states.apply(lambda x: x.float() if x.is_floating_point() else x)
        with training_mode(q_net, False), set_recurrent_mode(states.batch_dims > 1):
            q = q_net(states.clone(False))["action_value"].float()
            replaced = states.clone(False)
            replaced["image"] = _replaced(states["image"], replacement) if images is None else images.float()
            q_new = q_net(replaced)["action_value"].float()
    finally:
        hook.remove()
    return q, q_new, features[0].float().reshape(-1, features[0].shape[-1])


def per_state_effect(q_net: torch.nn.Module, states: TensorDictBase, replacement: str = "blank",
                     images: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor] | None:
    """For each state: the largest |ΔQ| over the moves and whether the greedy valid move changes when its frame
    is replaced (as in `image_effect`); None for a network without branch I."""
    if image_branch_of(q_net) is None or "image" not in states.keys():
        return None
    q, q_new, _ = _passes(q_net, states, replacement, images)
    mask = states.get("action_mask", None)
    return (q_new - q).abs().amax(-1), _greedy(q_new, mask) != _greedy(q, mask)


def image_effect(q_net: torch.nn.Module, states: TensorDictBase, replacement: str = "foreign",
                 images: torch.Tensor | None = None) -> ImageEffect | None:
    """Branch I's zeros and its effect on the decision over `states` (batch dims first, e.g. ``[N]`` or a
    DRQN* slice ``[N, T]``), with dropout off as when acting. None for a network without branch I.

    Each state's ``image`` is replaced by `images` when given (e.g. the same scenes in fog), else by
    `replacement`; the greedy move is taken among the ``action_mask``'s valid moves where the batch has one."""
    if image_branch_of(q_net) is None or "image" not in states.keys():
        return None
    q, q_new, out = _passes(q_net, states, replacement, images)
    mask = states.get("action_mask", None)
    valid_q = q if mask is None else q.masked_fill(~mask, float("nan"))
    spread = (valid_q.nan_to_num(float("-inf")).amax(-1) - valid_q.nan_to_num(float("inf")).amin(-1))
    spread = spread[torch.isfinite(spread)]
    return ImageEffect(
        states=int(q.shape[:-1].numel()),
        zero_share=round(float((out == 0).float().mean()), 6),
        dead_units=int((out == 0).all(0).sum()),
        q_spread=round(float(spread.mean()) if spread.numel() else 0.0, 6),
        mean_abs_dq=round(float((q_new - q).abs().mean()), 6),
        action_changed=round(float((_greedy(q_new, mask) != _greedy(q, mask)).float().mean()), 6),
    )


__all__ = ["REPLACEMENTS", "ImageEffect", "image_effect", "per_state_effect"]
