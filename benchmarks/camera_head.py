"""What limits the camera's occupancy head (`algo.camera_map`): branch I and the head trained offline on a run's
replay memory (the frames and `ahead_occupancy` labels of its training forest), under several training recipes,
then scored like `benchmarks/camera_map.py` on states of an unseen forest (precision / recall at p >= 0.5 per
distance ahead).

    python benchmarks/camera_head.py runs/<run with algo.camera_map=true> --updates 2000

Recipes: the run's own head as trained; afresh at the run's rates (branch I at `learner.image_lr_scale` × lr, the
head at lr); afresh at lr for both; the same with the blocked class weighted 3× (`pos_weight`). Counts, not times.

    python benchmarks/camera_head.py runs/<run> --ceiling --updates 20000 --every 2500 [--forests K] [--head conv]

`--forests K` adds the frames of K other forests to the training set (does the head generalise from more worlds?).

`--ceiling` asks what the frame can tell at all: branch I and the head trained afresh at lr on 90 % of the replay,
as long as `--updates` says, and scored every `--every` updates on the held-out 10 % of the training forest and on
the unseen forest, at p >= 0.5 and at the threshold that maximises F1 per distance (so that a head's calibration is
not mistaken for what it sees). Held-out high and unseen low: the frames of one forest are too few to generalise;
both low: the 84×84 grey frame, or branch I, does not carry the wedge's occupancy. `--head conv` makes the fresh
head read branch I's last conv stage flattened (where in the frame things are) instead of its dense 256.
"""

from __future__ import annotations

import argparse

import torch
from torch import nn
from torchrl.envs.utils import ExplorationType, set_exploration_type

from modules import make_policy
from modules.q_network import AHEAD, PREDICTED_BLOCKED, ImageBranch, encoder_of
from pipeline.training.agent import load_agent


def rollout(agent, policy, world_seed: int, states: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Frames and wedge labels of `states` steps of `policy` in forest `world_seed` (random starts, as in training)."""
    env = agent.env_factory.with_env(seed=world_seed)()
    env.set_seed(0)
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        visited = env.rollout(states, policy, break_when_any_done=False)
    env.close()
    return visited["image"].float(), visited["ahead_occupancy"]


def per_distance(branch: ImageBranch, head: nn.Linear, frames: torch.Tensor, labels: torch.Tensor):
    """For each distance ahead, the labelled cells' truth (blocked) and the head's probability that they are."""
    with torch.no_grad():
        _, hidden = branch.eval()(frames, with_hidden=True, hidden=reads(branch, head))
        blocked = torch.sigmoid(head(hidden)).view(labels.shape)
    for k in range(AHEAD):
        known = labels[:, k] >= 0
        yield labels[:, k][known] > 0.5, blocked[:, k][known]


def reads(branch: ImageBranch, head: nn.Linear) -> str:
    """The layer of branch I a head of this width reads (`NetworkConfig.camera_head`: dense or conv)."""
    return next(kind for kind, width in branch.hidden_width.items() if width == head.in_features)


def precision_recall(truth: torch.Tensor, said: torch.Tensor) -> tuple[float, float]:
    tp = int((truth & said).sum())
    return tp / max(int(said.sum()), 1), tp / max(int(truth.sum()), 1)


def scores(branch: ImageBranch, head: nn.Linear, frames: torch.Tensor, labels: torch.Tensor) -> str:
    """Precision / recall per distance ahead at the head's own threshold (p >= PREDICTED_BLOCKED)."""
    cells = (precision_recall(truth, p >= PREDICTED_BLOCKED) for truth, p in per_distance(branch, head, frames, labels))
    return " ".join(f"{precision:.2f}/{recall:.2f}" for precision, recall in cells)


def best_f1(branch: ImageBranch, head: nn.Linear, frames: torch.Tensor, labels: torch.Tensor) -> str:
    """Per distance ahead: the threshold with the best F1 over the labelled cells, and its precision / recall."""
    cells = []
    for truth, p in per_distance(branch, head, frames, labels):
        best = (0.0, 0.5, 0.0, 0.0)
        for threshold in torch.linspace(0.05, 0.95, 19).tolist():
            precision, recall = precision_recall(truth, p >= threshold)
            f1 = 2 * precision * recall / max(precision + recall, 1e-9)
            best = max(best, (f1, threshold, precision, recall))
        cells.append(f"{best[2]:.2f}/{best[3]:.2f}@{best[1]:.2f}")
    return " ".join(cells)


def fit(branch: ImageBranch, head: nn.Linear, frames: torch.Tensor, labels: torch.Tensor, *, lr_branch: float,
        lr_head: float, updates: int, pos_weight: float = 1.0, batch: int = 32,
        optimizer: torch.optim.Optimizer | None = None) -> torch.optim.Optimizer:
    """`updates` mini-batches of the masked BCE on (frames, labels); returns the optimiser, to go on with it."""
    optimizer = optimizer or torch.optim.Adam([{"params": branch.parameters(), "lr": lr_branch},
                                               {"params": head.parameters(), "lr": lr_head}])
    branch.train()
    weight = torch.tensor(pos_weight)
    for _ in range(updates):
        index = torch.randint(0, len(frames), (batch,))
        _, hidden = branch(frames[index], with_hidden=True, hidden=reads(branch, head))
        target = labels[index].reshape(batch, -1)
        known = target >= 0
        bce = nn.functional.binary_cross_entropy_with_logits(head(hidden), target.clamp(min=0), reduction="none",
                                                             pos_weight=weight)
        loss = (bce * known).sum() / known.sum().clamp(min=1)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return optimizer


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", help="a training run with algo.camera_map=true")
    parser.add_argument("--updates", type=int, default=2000, help="mini-batches of 32 per recipe")
    parser.add_argument("--world-seed", type=int, default=1000, help="the unseen forest the heads are scored on")
    parser.add_argument("--states", type=int, default=1500)
    parser.add_argument("--ceiling", action="store_true", help="one long fit, scored as it goes (see above)")
    parser.add_argument("--every", type=int, default=2500, help="with --ceiling: updates between scores")
    parser.add_argument("--forests", type=int, default=0,
                        help="add the frames of K other forests (world seeds 1..K, the run's policy at ε 0.05)")
    parser.add_argument("--states-per-forest", type=int, default=4000)
    parser.add_argument("--head", choices=("dense", "conv"), default=None,
                        help="with --ceiling: what the fresh head reads (default: the run's algo.camera_head)")
    args = parser.parse_args()
    torch.manual_seed(0)
    _, agent = load_agent(args.run)
    encoder = encoder_of(agent.q_net)
    if encoder is None or encoder.ahead_head is None:
        raise SystemExit("error: this run's network has no occupancy head (trained without algo.camera_map)")
    stored = agent.replay[:len(agent.replay)]
    frames, labels = stored["image"].float(), stored["ahead_occupancy"]
    policy = make_policy(agent.q_net, epsilon=0.05, action_spec=agent.action_spec)
    test_frames, test_labels = rollout(agent, policy, args.world_seed, args.states)
    if args.forests:  # frames of other forests (world seeds 1..K, none of them the test's) join the training set
        more = [rollout(agent, policy, seed, args.states_per_forest) for seed in range(1, args.forests + 1)]
        frames = torch.cat([frames, *(f for f, _ in more)])
        labels = torch.cat([labels, *(lab for _, lab in more)])
    share = float((labels > 0.5).sum() / (labels >= 0).sum())
    print(f"{args.run}: {len(frames)} replayed frames ({share:.0%} of labelled cells blocked), scored on "
          f"{len(test_frames)} states of forest {args.world_seed}; precision/recall, 1..{AHEAD} cells ahead")
    print(f"  the run's head: {scores(encoder.image_branch, encoder.ahead_head, test_frames, test_labels)}", flush=True)
    lr, scale = agent.learner_cfg.lr, agent.learner_cfg.image_lr_scale
    activation = agent.config.algo.image_activation
    if args.ceiling:
        ceiling(frames, labels, test_frames, test_labels, lr=lr, activation=activation, updates=args.updates,
                every=args.every, outputs=encoder.ahead_head.out_features,
                layer=args.head or agent.config.algo.camera_head)
        return
    for name, lr_branch, pos_weight in ((f"afresh, branch I at {lr * scale:g}, head at {lr:g}", lr * scale, 1.0),
                                        (f"afresh, both at {lr:g}", lr, 1.0),
                                        (f"afresh, both at {lr:g}, blocked weighted 3x", lr, 3.0)):
        branch, head = ImageBranch(activation=activation), nn.Linear(256, encoder.ahead_head.out_features)
        fit(branch, head, frames, labels, lr_branch=lr_branch, lr_head=lr, updates=args.updates,
            pos_weight=pos_weight)
        print(f"  {name}: {scores(branch, head, test_frames, test_labels)}", flush=True)


def ceiling(frames, labels, test_frames, test_labels, *, lr: float, activation: str, updates: int, every: int,
            outputs: int, layer: str = "dense") -> None:
    """One fit afresh at `lr` on 90 % of the replay, scored every `every` updates (held-out 10 %, unseen forest);
    the head reads branch I's `layer` (dense or conv)."""
    order = torch.randperm(len(frames))
    held, fitted = order[:len(frames) // 10], order[len(frames) // 10:]
    branch = ImageBranch(activation=activation)
    head = nn.Linear(branch.hidden_width[layer], outputs)
    print(f"  a fresh head on branch I's {reads(branch, head)} layer ({head.in_features} features)", flush=True)
    optimizer, done = None, 0
    while done < updates:
        step = min(every, updates - done)
        optimizer = fit(branch, head, frames[fitted], labels[fitted], lr_branch=lr, lr_head=lr, updates=step,
                        optimizer=optimizer)
        done += step
        print(f"  {done} updates: held-out {scores(branch, head, frames[held], labels[held])} | best F1 "
              f"{best_f1(branch, head, frames[held], labels[held])}", flush=True)
        print(f"  {' ' * len(str(done))}          unseen {scores(branch, head, test_frames, test_labels)} | best F1 "
              f"{best_f1(branch, head, test_frames, test_labels)}", flush=True)


if __name__ == "__main__":
    main()
