"""The replay memory B_mr of Algorithm 1: 800 transitions, mini-batches of 32 (Table hyper-parameters)."""

from __future__ import annotations

from tensordict import TensorDictBase
from torchrl.data import LazyTensorStorage, RandomSampler, SliceSampler, TensorDictReplayBuffer

# What the learner never reads: the raw camera frames stay out of the replay (the network reads "image").
NOT_REPLAYED = ("pixels", "depth", ("next", "pixels"), ("next", "depth"))


def make_replay_buffer(size: int = 800, batch_size: int = 32, *, sequence_length: int | None = None,
                       ) -> TensorDictReplayBuffer:
    """Uniform transitions (DQN*, DDQN*, EDDQN) or, with `sequence_length`, slices of episodes (DRQN*).

    DRQN* "extracts sequential episodes from random positions within the memory replay": a `SliceSampler`
    draws `batch_size // sequence_length` slices of exactly `sequence_length` steps that never cross an
    episode end; `as_sequences` shapes such a batch as [slices, time] for the recurrent loss.
    """
    if sequence_length is None:
        sampler = RandomSampler()
    else:
        if batch_size % sequence_length:
            raise ValueError(f"learner.batch_size ({batch_size}) must be a multiple of learner.sequence_length "
                             f"({sequence_length}) for DRQN*")
        sampler = SliceSampler(slice_len=sequence_length, end_key=("next", "done"), strict_length=True)
    return TensorDictReplayBuffer(storage=LazyTensorStorage(size), sampler=sampler, batch_size=batch_size)


def as_sequences(batch: TensorDictBase, sequence_length: int | None) -> TensorDictBase:
    return batch if sequence_length is None else batch.reshape(-1, sequence_length)
