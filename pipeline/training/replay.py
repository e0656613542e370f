"""The replay memory B_mr of Algorithm 1: 800 transitions, mini-batches of 32 (Table hyper-parameters)."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import LazyTensorStorage, RandomSampler, SliceSampler, TensorDictReplayBuffer
from torchrl.envs.transforms import Compose, DTypeCastTransform, MultiStepTransform

from modules.configs import LearnerConfig
from pipeline.training.prioritized_replay import FlatPrioritizedSampler

# What the learner never reads: the raw camera frames stay out of the replay (the network reads "image").
NOT_REPLAYED = ("pixels", "depth", ("next", "pixels"), ("next", "depth"))
IMAGE_KEYS = ("image", ("next", "image"))


def bf16_stored_keys(in_keys, precision: str) -> tuple:
    """The frames the replay may keep in bf16 without changing a single number the learner computes: under bf16
    autocast the image branch's first convolution casts its input to bf16 anyway (round to nearest even, as
    `Tensor.to` does), and bf16 → fp32 → bf16 is exact. That halves the replay's memory and each checkpoint
    (1.1 GB → 0.57 GB for 20 000 transitions with images). In fp32 the frames stay fp32."""
    return IMAGE_KEYS if precision == "bf16" and "image" in list(in_keys) else ()


class MultiStepTargets(MultiStepTransform):
    """TorchRL's ``MultiStepTransform`` (n-step transitions on ``extend``: the discounted reward of up to n steps,
    the observation n steps on, ``steps_to_next_obs`` for the TD(0) estimator's γ^k), with the window's end flags.

    The library's transform gathers every ``next`` entry from the window's last step *except* the done keys,
    which stay those of the first step: a window that reaches T_cell before its n-th step then bootstraps from
    the terminal observation as if it were not terminal (``terminated`` False, γ^k·v(s_T) added). Here each done
    key is also copied under another name, which is gathered like any entry, and put back in its place."""

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase | None:
        tensordict = tensordict.copy()  # shallow: the caller's batch (the collector's) keeps its keys
        nxt = tensordict.get("next").copy()
        for key in self.done_keys:
            nxt.set(_end_key(key), nxt.get(key))
        tensordict.set("next", nxt)
        out = super()._inv_call(tensordict)
        if out is not None:
            nxt = out.get("next")
            for key in self.done_keys:
                nxt.set(key, nxt.pop(_end_key(key)))
        return out


def _end_key(key: str) -> str:
    return f"{key}_at_window_end"


def make_replay_buffer(size: int, batch_size: int, *, sequence_length: int | None = None,
                       bf16_keys: tuple = (), n_steps: int = LearnerConfig.n_steps, gamma: float | None = None,
                       priority: tuple[float, float] | None = None, seed: int = 0) -> TensorDictReplayBuffer:
    """Uniform transitions (DQN*, DDQN*, EDDQN) or, with `sequence_length`, slices of episodes (DRQN*).

    DRQN* "extracts sequential episodes from random positions within the memory replay": a `SliceSampler`
    draws `batch_size // sequence_length` slices of exactly `sequence_length` steps that never cross an
    episode end; `as_sequences` shapes such a batch as [slices, time] for the recurrent loss.

    `bf16_keys` are stored in bf16 and sampled as fp32 (TorchRL's `DTypeCastTransform`: its inverse runs on
    `extend`, its forward on `sample`); see `bf16_stored_keys`.

    `size` and `batch_size` are `learner.buffer_size` and `learner.batch_size` (LearnerConfig holds their defaults).
    `n_steps` > 1 stores n-step transitions (`MultiStepTargets`, discounted by `gamma`, then required): each `extend`
    must then be one stretch of consecutive steps of one env (the single collector's batches), longer than `n_steps`;
    the last `n_steps` of each wait for the next `extend` (a resume starts that window afresh, so it drops them).

    `priority` = (alpha, beta) draws transitions by their TD error instead (`FlatPrioritizedSampler`, its masses
    from a generator seeded by `seed`); the caller hands each updated batch to `update_tensordict_priority`.
    """
    if priority is not None and sequence_length is not None:
        raise ValueError("learner.prioritized works with the feed-forward algorithms (dqn, ddqn, eddqn), "
                         "not with DRQN*'s slices")
    if priority is not None:
        sampler = FlatPrioritizedSampler(size, *priority)
    elif sequence_length is None:
        sampler = RandomSampler()
    else:
        if batch_size % sequence_length:
            raise ValueError(f"learner.batch_size ({batch_size}) must be a multiple of learner.sequence_length "
                             f"({sequence_length}) for DRQN*")
        sampler = SliceSampler(slice_len=sequence_length, end_key=("next", "done"), strict_length=True)
    transforms = []
    if bf16_keys:
        keys = list(bf16_keys)
        transforms.append(DTypeCastTransform(dtype_in=torch.bfloat16, dtype_out=torch.float32, in_keys=keys,
                                             in_keys_inv=keys))
    if n_steps > 1:  # last: Compose inverts in reverse order, so the n-step sums see the collected frames
        if gamma is None:
            raise ValueError(f"n_steps={n_steps} discounts by gamma: pass learner.gamma")
        transforms.append(MultiStepTargets(n_steps, gamma))
    transform = None if not transforms else transforms[0] if len(transforms) == 1 else Compose(*transforms)
    return TensorDictReplayBuffer(storage=LazyTensorStorage(size), sampler=sampler, batch_size=batch_size,
                                  transform=transform, priority_key="td_error",
                                  generator=None if priority is None else torch.Generator().manual_seed(int(seed)))


def as_sequences(batch: TensorDictBase, sequence_length: int | None) -> TensorDictBase:
    return batch if sequence_length is None else batch.reshape(-1, sequence_length)
