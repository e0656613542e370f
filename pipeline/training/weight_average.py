"""The weights a training run ends with, averaged over its updates (`learner.weight_average`, off by default).

Training never reads the average: acting and the TD targets use θ and θ̂ as Algorithm 1 has them, so a run with an
average collects and updates exactly as the same run without one. The average (torch's `AveragedModel`: the plain
mean of SWA, or an exponential moving average) takes θ after every update once `average_start_frames` have been
collected; when the run finishes it becomes θ and θ̂, so the greedy evaluation, the checkpoint and every mission
flown from it start from the average. The average is a checkpoint component, so a resumed run keeps it.
"""

from __future__ import annotations

import torch
from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn

from modules import Learner, LearnerConfig


def make_weight_average(q_net: torch.nn.Module, config: LearnerConfig) -> AveragedModel | None:
    """An average of `q_net`'s parameters as `config.weight_average` asks (None when it is off)."""
    if config.weight_average is None:
        return None
    if config.weight_average == "ema":
        return AveragedModel(q_net, multi_avg_fn=get_ema_multi_avg_fn(config.ema_decay))
    return AveragedModel(q_net)  # "swa": the running mean


def finish_with_average(average: AveragedModel, q_net: torch.nn.Module, learner: Learner) -> bool:
    """Make the average θ (`q_net`'s parameters, which the loss shares) and θ̂; False when it never took an update."""
    if int(average.n_averaged) == 0:
        return False
    loss = learner.loss
    with torch.no_grad():
        for mean, param in zip(average.module.parameters(), q_net.parameters(), strict=True):
            param.copy_(mean)
        online = loss.value_network_params
        for key, target in loss.target_value_network_params.items(True, True):
            target.data.copy_(online.get(key))  # as if the C-step copy had just been made
    return True
