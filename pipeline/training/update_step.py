"""One learning round of Algorithm 1 from the replay, the same in training and in missions that learn online
(the paper's second phase): the schedules set for the frame count (learning rate, priority β), then `updates`
mini-batches sampled, moved to the learner's device, learned from, their priorities written back, and the weight
average updated. Training calls it after each collected batch, a mission after each decision map."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase

from modules import Learner, LearnerConfig
from pipeline.training.replay import as_sequences


@dataclass
class UpdateStep:
    learner: Learner
    replay: object  # the TorchRL replay buffer (pipeline/training/replay.py)
    config: LearnerConfig
    sequence_length: int | None  # DRQN*: replayed slice length; None for feed-forward networks
    device: torch.device  # where the learner lives: every sample goes there
    q_net: torch.nn.Module | None = None  # the online network (for the weight average and the acting copy)
    weight_average: torch.optim.swa_utils.AveragedModel | None = None
    acting_net: torch.nn.Module | None = None  # a copy that acts elsewhere (a CPU policy, a CUDA learner): it gets
    # the learned weights after each round; None where the policy acts with the learner's own network

    def ready(self, warmup_frames: int = 0) -> bool:
        """Whether the replay holds enough transitions to learn from (a batch, and `warmup_frames`)."""
        return len(self.replay) >= max(warmup_frames, self.config.batch_size)

    def __call__(self, frames: int, updates: int = 1) -> tuple[list[float], list[TensorDictBase]]:
        """`updates` gradient steps with the schedules at `frames` env steps; their losses and samples."""
        self.learner.set_lr(self.config.lr_at(frames))  # a function of frames, so a resume follows it
        if self.config.prioritized:
            self.replay.sampler.beta = self.config.priority_beta_at(frames)
        losses, samples = [], []
        for _ in range(updates):
            sample = as_sequences(self.replay.sample(), self.sequence_length).to(self.device)
            losses.append(float(self.learner.update(sample)))
            self.replay.update_tensordict_priority(sample)  # the loss wrote "td_error"; uniform replay: a no-op
            samples.append(sample)
            if self.weight_average is not None and frames >= self.config.average_start_frames:
                self.weight_average.update_parameters(self.q_net)
        if self.acting_net is not None:
            self.acting_net.load_state_dict(self.q_net.state_dict())
        return losses, samples


def learner_device(learner: Learner) -> torch.device:
    """The device of the learner's parameters (the loss holds the online and target networks)."""
    return next(learner.loss.parameters()).device
