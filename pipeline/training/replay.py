"""The replay memory B_mr of Algorithm 1: 800 transitions, mini-batches of 32 (Table hyper-parameters)."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import LazyTensorStorage, RandomSampler, SliceSampler, TensorDictReplayBuffer
from torchrl.envs.transforms import DTypeCastTransform

# What the learner never reads: the raw camera frames stay out of the replay (the network reads "image").
NOT_REPLAYED = ("pixels", "depth", ("next", "pixels"), ("next", "depth"))
IMAGE_KEYS = ("image", ("next", "image"))


def bf16_stored_keys(in_keys, precision: str) -> tuple:
    """The frames the replay may keep in bf16 without changing a single number the learner computes: under bf16
    autocast the image branch's first convolution casts its input to bf16 anyway (round to nearest even, as
    `Tensor.to` does), and bf16 → fp32 → bf16 is exact. That halves the replay's memory and each checkpoint
    (1.1 GB → 0.57 GB for 20 000 transitions with images). In fp32 the frames stay fp32."""
    return IMAGE_KEYS if precision == "bf16" and "image" in list(in_keys) else ()


def make_replay_buffer(size: int = 800, batch_size: int = 32, *, sequence_length: int | None = None,
                       bf16_keys: tuple = ()) -> TensorDictReplayBuffer:
    """Uniform transitions (DQN*, DDQN*, EDDQN) or, with `sequence_length`, slices of episodes (DRQN*).

    DRQN* "extracts sequential episodes from random positions within the memory replay": a `SliceSampler`
    draws `batch_size // sequence_length` slices of exactly `sequence_length` steps that never cross an
    episode end; `as_sequences` shapes such a batch as [slices, time] for the recurrent loss.

    `bf16_keys` are stored in bf16 and sampled as fp32 (TorchRL's `DTypeCastTransform`: its inverse runs on
    `extend`, its forward on `sample`); see `bf16_stored_keys`.
    """
    if sequence_length is None:
        sampler = RandomSampler()
    else:
        if batch_size % sequence_length:
            raise ValueError(f"learner.batch_size ({batch_size}) must be a multiple of learner.sequence_length "
                             f"({sequence_length}) for DRQN*")
        sampler = SliceSampler(slice_len=sequence_length, end_key=("next", "done"), strict_length=True)
    transform = None
    if bf16_keys:
        keys = list(bf16_keys)
        transform = DTypeCastTransform(dtype_in=torch.bfloat16, dtype_out=torch.float32, in_keys=keys,
                                       in_keys_inv=keys)
    return TensorDictReplayBuffer(storage=LazyTensorStorage(size), sampler=sampler, batch_size=batch_size,
                                  transform=transform)


def as_sequences(batch: TensorDictBase, sequence_length: int | None) -> TensorDictBase:
    return batch if sequence_length is None else batch.reshape(-1, sequence_length)
