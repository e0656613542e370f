"""Learner throughput: EDDQN updates/s at batch 32, TorchRL loss + optimiser versus a plain PyTorch loop.

Both paths train the same network (Table network_structure, identical initial weights) on the same batch
with the same update: dropout on for Q(s, a), off for the target passes, the online argmax over the next
state's valid moves, y = r − γ·(1 − terminated)·Q̂(s', a*), MSE, Adam, a hard target copy every C = 10
updates. The TorchRL path is ``modules.make_learner("eddqn").update`` (``DQNLoss`` + ``QTargetEstimator`` +
``HardUpdate``); the plain path is the hand-written equivalent. The paths alternate in short rounds so that
machine noise hits both. Goal: ratio (TorchRL / plain) >= 0.9.

    python benchmarks/learner.py [--batch-size 32] [--rounds 4] [--updates 5] [--threads N]
"""

from __future__ import annotations

import argparse
import copy
import time
from collections.abc import Callable

import torch
import torch.nn.functional as F
from tensordict import TensorDict

from modules import LearnerConfig, make_learner, make_q_network
from modules.q_network import DualBranchNet


def synthetic_batch(batch_size: int, seed: int) -> TensorDict:
    """Random transitions with the env's keys and shapes (the learner's cost does not depend on the values)."""
    g = torch.Generator().manual_seed(seed)

    def obs() -> dict[str, torch.Tensor]:
        mask = torch.rand(batch_size, 4, generator=g) < 0.75
        mask[:, 0] = True  # at least one valid move
        return {
            "image": torch.rand(batch_size, 1, 84, 84, generator=g) * 2 - 1,
            "decision_map": torch.rand(batch_size, 10, 10, generator=g) * 2 - 1,
            "action_mask": mask,
        }

    done = torch.rand(batch_size, 1, generator=g) < 0.1
    return TensorDict(
        **obs(),
        action=torch.randint(4, (batch_size,), generator=g),
        next=TensorDict(
            **obs(),
            reward=torch.full((batch_size, 1), -0.04),
            done=done,
            terminated=done.clone(),
            batch_size=[batch_size],
        ),
        batch_size=[batch_size],
    )


class PlainEDDQN:
    """The same EDDQN update written against torch only: two network copies, Adam, a copy every C steps."""

    def __init__(self, online: DualBranchNet, config: LearnerConfig) -> None:
        self.online = online
        self.target = copy.deepcopy(online).requires_grad_(False).eval()
        self.optimizer = torch.optim.Adam(online.parameters(), lr=config.lr, betas=config.betas)
        self.gamma = config.gamma
        self.interval = config.target_update_interval
        self.steps = 0

    def loss(self, batch: TensorDict) -> torch.Tensor:
        nxt = batch["next"]
        q = self.online(batch["image"], batch["decision_map"]).gather(-1, batch["action"].unsqueeze(-1))
        with torch.no_grad():
            training = self.online.training
            self.online.eval()
            chooser = self.online(nxt["image"], nxt["decision_map"]).masked_fill(~nxt["action_mask"], -torch.inf)
            self.online.train(training)
            bootstrap = self.target(nxt["image"], nxt["decision_map"]).gather(-1, chooser.argmax(-1, keepdim=True))
            y = nxt["reward"] - self.gamma * (~nxt["terminated"]) * bootstrap
        return F.mse_loss(q, y)

    def update(self, batch: TensorDict) -> torch.Tensor:
        loss = self.loss(batch)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        self.steps += 1
        if self.steps % self.interval == 0:
            self.target.load_state_dict(self.online.state_dict())
        return loss.detach()


def timed(update: Callable[[TensorDict], torch.Tensor], batch: TensorDict, n: int) -> float:
    start = time.perf_counter()
    for _ in range(n):
        update(batch)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--updates", type=int, default=5, help="updates per path per round")
    parser.add_argument("--threads", type=int, default=None, help="torch intra-op threads (default: torch's)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    config = LearnerConfig(batch_size=args.batch_size)

    net = make_q_network("eddqn")
    plain = PlainEDDQN(copy.deepcopy(net.module), config)
    learner = make_learner("eddqn", net, config=config)
    batch = synthetic_batch(args.batch_size, args.seed)

    # Same network, same target: without dropout both paths give the same loss on the same batch.
    learner.loss.eval()
    plain.online.eval()
    torchrl_loss, plain_loss = learner.loss(batch.clone())["loss"].item(), plain.loss(batch).item()
    learner.loss.train()
    plain.online.train()
    print(f"same loss without dropout: torchrl {torchrl_loss:.6f}  plain {plain_loss:.6f}")
    if abs(torchrl_loss - plain_loss) > 1e-5 * max(1.0, abs(plain_loss)):
        raise SystemExit("the two paths do not compute the same update")

    def torchrl_update(b: TensorDict) -> torch.Tensor:
        return learner.update(b.clone(False))  # the loss writes td_error into its input

    for update in (torchrl_update, plain.update):  # warm-up: allocator, Adam state
        timed(update, batch, 2)
    totals = {"torchrl": 0.0, "plain": 0.0}
    print(f"batch {args.batch_size}, {torch.get_num_threads()} threads, {args.rounds} rounds x {args.updates} updates")
    for r in range(args.rounds):
        t_torchrl = timed(torchrl_update, batch, args.updates)
        t_plain = timed(plain.update, batch, args.updates)
        totals["torchrl"] += t_torchrl
        totals["plain"] += t_plain
        print(
            f"  round {r}: torchrl {1e3 * t_torchrl / args.updates:6.1f} ms/update, "
            f"plain {1e3 * t_plain / args.updates:6.1f} ms/update"
        )
    n = args.rounds * args.updates
    rate = {k: n / v for k, v in totals.items()}
    print(f"torchrl loss+optimizer: {rate['torchrl']:.2f} updates/s")
    print(f"plain pytorch loop:     {rate['plain']:.2f} updates/s")
    print(f"ratio torchrl / plain:  {rate['torchrl'] / rate['plain']:.3f} (goal >= 0.9)")


if __name__ == "__main__":
    main()
