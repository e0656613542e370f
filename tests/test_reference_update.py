"""`Learner.update` (TorchRL's DQNLoss, canopy's target estimator, HardUpdate, Adam) is the update written against
torch alone (`modules.reference_update`), for the three algorithms, from the same initial network and batches: the
same gradients from the first update, the same losses over five updates and two target copies. (Weights are not
compared after Adam's steps: its first steps move each weight by about ±lr whatever the gradient's size, so a
gradient within float noise of zero may step either way.)"""

from __future__ import annotations

import copy

import pytest
import torch

from modules import LearnerConfig, NetworkConfig, make_learner, make_q_network
from modules.reference_update import ReferenceUpdate

# The reference leaves out what the TorchRL path adds on top: the clutter loss, branch I's own rate, bf16.
CONFIG = LearnerConfig(precision="fp32", clutter_weight=0.0, image_lr_scale=1.0, target_update_interval=2)


def batch(n: int, seed: int):
    from tensordict import TensorDict

    g = torch.Generator().manual_seed(seed)

    def obs() -> dict:
        mask = torch.rand(n, 4, generator=g) < 0.6
        mask[:, 1] = True
        return {"image": torch.rand(n, 1, 84, 84, generator=g) * 2 - 1,
                "decision_map": torch.randint(-2, 3, (n, 10, 10), generator=g).float() / 2,
                "visits": torch.randint(0, 4, (n, 10, 10), generator=g).float(), "action_mask": mask}

    done = torch.rand(n, 1, generator=g) < 0.2
    nxt = TensorDict({**obs(), "reward": torch.randn(n, 1, generator=g), "done": done, "terminated": done.clone()},
                     [n])
    return TensorDict({**obs(), "action": torch.randint(4, (n,), generator=g), "next": nxt}, [n])


@pytest.mark.parametrize("algo", ["dqn", "ddqn", "eddqn"])
def test_the_learners_update_is_the_torch_only_update(algo):
    torch.manual_seed(0)
    q_network = make_q_network(algo, network=NetworkConfig(plan_prior=False, camera_map=False))  # the Q-loss alone
    reference = ReferenceUpdate(copy.deepcopy(q_network.module), CONFIG, algo)
    learner = make_learner(algo, q_network, config=CONFIG)
    learner.loss.eval()  # dropout off on both paths: the same forward passes
    reference.online.eval()
    theirs_params = dict(reference.online.named_parameters())
    for step in range(5):  # target copies after updates 2 and 4: the bootstraps of 3 and 5 read the copied weights
        data = batch(16, step)
        ours = learner.update(data.clone())
        theirs = reference.update(data)
        assert ours.item() == pytest.approx(theirs.item(), rel=1e-4, abs=1e-6), step
        if step == 0:  # the same weights went in: every gradient is the reference's (channels_last rounds apart)
            for name, p in q_network.module.named_parameters():
                want = theirs_params[name].grad
                assert (p.grad - want).abs().max() <= 1e-4 * want.abs().max() + 1e-9, name
