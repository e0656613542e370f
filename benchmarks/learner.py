"""Learner throughput: EDDQN updates/s at batch 32, TorchRL loss + optimiser versus a plain PyTorch loop, then
fp32 versus bf16 autocast (with and without channels_last conv weights) for the update and for acting.

Both paths train the same network (Table network_structure, identical initial weights) on the same batch
with the same update: dropout on for Q(s, a), off for the target passes, the online argmax over the next
state's valid moves, y = r − γ·(1 − terminated)·Q̂(s', a*), MSE, Adam, a hard target copy every C = 10
updates. The TorchRL path is ``modules.make_learner("eddqn").update`` (``DQNLoss`` + ``QTargetEstimator`` +
``HardUpdate``); the plain path is the hand-written equivalent. The paths alternate in short rounds so that
machine noise hits both. Goal: ratio (TorchRL / plain) >= 0.9. That comparison is fp32 on both sides.

The precision part (issue 12) builds ``make_learner("eddqn", config=LearnerConfig(precision=...))`` three times
from the same initial network: fp32, bf16 with contiguous conv weights, and bf16 with channels_last ones (what
``precision=bf16`` / ``auto`` on a bf16 machine gives), and times their updates in alternating rounds; then it
times one-frame acting forwards (batch 1, eval, no grad) of the network in fp32 / bf16, each with and without
channels_last.

The order part times the image branch as built (each stage pools, then applies its ReLU) against the same
weights in Table network_structure's order (conv → ReLU → pool): the values and gradients are the same bit for bit
(tests/test_networks.py), so only the time differs; updates under ``learner.precision=auto``, then one-frame acting.

The replay part times one mini-batch of the replay memory, uniform (``RandomSampler``) against prioritised
(``learner.prioritized``: ``pipeline.training.prioritized_replay``), on a full 20 000-transition memory of grid-only
transitions: ``sample()`` then ``update_tensordict_priority`` with a TD error per transition, as the train loop does.

The roofline part (issue 45) times the main job's own update (DDQN*, today's default network and learner, fp32)
against this machine's matmul rate: the update's FLOPs counted by torch's ``FlopCounterMode`` (convolutions and
matrix products, forward and backward), the rate the best of three square fp32 GEMMs (512, 1024, 2048) reaches on
the same threads, alternating rounds with the updates. It prints ms/update, the phases of the update (the loss's
forward passes, backward, Adam, the target copy), the roofline time (FLOPs ÷ that rate) and their ratio.

    python benchmarks/learner.py [--batch-size 32] [--rounds 4] [--updates 5] [--frames 50] [--threads N]
        [--part all|torchrl|precision|order|replay|roofline]
"""

from __future__ import annotations

import argparse
import copy
import time
from collections.abc import Callable

import torch
from tensordict import TensorDict

from modules import LearnerConfig, NetworkConfig, make_learner, make_q_network
from modules.precision import autocast, use_channels_last
from modules.q_network import table_order
from modules.reference_update import ReferenceUpdate


def synthetic_batch(batch_size: int, seed: int, image: bool = True) -> TensorDict:
    """Random transitions with the env's keys and shapes (the learner's cost does not depend on the values);
    without `image`, the map-only ones."""
    g = torch.Generator().manual_seed(seed)

    def obs() -> dict[str, torch.Tensor]:
        mask = torch.rand(batch_size, 4, generator=g) < 0.75
        mask[:, 0] = True  # at least one valid move
        frame = {"image": torch.rand(batch_size, 1, 84, 84, generator=g) * 2 - 1} if image else {}
        return {
            **frame,
            "decision_map": torch.rand(batch_size, 10, 10, generator=g) * 2 - 1,
            "visits": torch.randint(0, 4, (batch_size, 10, 10), generator=g).float(),  # the main job's visit plane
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


def timed(update: Callable[[TensorDict], torch.Tensor], batch: TensorDict, n: int) -> float:
    start = time.perf_counter()
    for _ in range(n):
        update(batch)
    return time.perf_counter() - start


def alternate(candidates: dict[str, Callable[[], float]], rounds: int, unit: str, per_call: int) -> dict[str, float]:
    """Run each candidate once per round, in turn, and print ms per ``unit``; returns the mean ms per unit."""
    totals = dict.fromkeys(candidates, 0.0)
    for r in range(rounds):
        figures = []
        for name, run in candidates.items():
            seconds = run()
            totals[name] += seconds
            figures.append(f"{name} {1e3 * seconds / per_call:6.2f}")
        print(f"  round {r}: " + ", ".join(figures) + f" ms/{unit}")
    return {name: 1e3 * total / (rounds * per_call) for name, total in totals.items()}


def compare_precisions(net: torch.nn.Module, batch: TensorDict, args: argparse.Namespace) -> None:
    """ms/update of fp32 and bf16 learners, each with contiguous and channels_last conv weights, from one initial
    network, alternating rounds."""
    variants = {"fp32": ("fp32", False), "fp32+cl": ("fp32", True), "bf16": ("bf16", False), "bf16+cl": ("bf16", True)}
    learners = {
        name: make_learner(
            "eddqn",
            copy.deepcopy(net),
            config=LearnerConfig(batch_size=args.batch_size, precision=precision),
            channels_last=channels_last,
        )
        for name, (precision, channels_last) in variants.items()
    }

    def runner(learner) -> Callable[[], float]:
        return lambda: timed(lambda b: learner.update(b.clone(False)), batch, args.updates)

    for learner in learners.values():
        runner(learner)()  # warm-up: oneDNN kernels, Adam state
    print(
        f"\nupdate, batch {args.batch_size}, {torch.get_num_threads()} threads, {args.rounds} rounds x "
        f"{args.updates} updates"
    )
    ms = alternate({name: runner(learner) for name, learner in learners.items()}, args.rounds, "update", args.updates)
    for name, value in ms.items():
        print(f"{name:8s} {value:7.1f} ms/update  speed-up over fp32 x{ms['fp32'] / value:.2f}")


def acting_runner(module: torch.nn.Module, precision: str, frame: TensorDict, frames: int) -> Callable[[], float]:
    """A round of ``frames`` one-frame forwards of ``module`` (eval, no grad, ``precision``); returns seconds."""

    def run() -> float:
        start = time.perf_counter()
        with torch.no_grad(), autocast(precision, "cpu"):
            for _ in range(frames):
                module(frame.clone(False))
        return time.perf_counter() - start

    return run


def compare_acting(net: torch.nn.Module, args: argparse.Namespace) -> None:
    """ms per one-frame forward (batch 1, eval, no grad), fp32 / bf16, each with and without channels_last."""
    frame = synthetic_batch(1, args.seed).exclude("next")
    nets = {}
    for name, precision, channels_last in (
        ("fp32", "fp32", False),
        ("fp32+cl", "fp32", True),
        ("bf16", "bf16", False),
        ("bf16+cl", "bf16", True),
    ):
        copy_ = copy.deepcopy(net).eval()
        nets[name] = (use_channels_last(copy_) if channels_last else copy_, precision)

    runners = {name: acting_runner(module, precision, frame, args.frames) for name, (module, precision) in nets.items()}
    for run in runners.values():
        run()  # warm-up
    print(f"\nacting, one frame, {torch.get_num_threads()} threads, {args.rounds} rounds x {args.frames} frames")
    ms = alternate(runners, args.rounds, "frame", args.frames)
    for name, value in ms.items():
        print(f"{name:8s} {value:7.2f} ms/frame   speed-up over fp32 x{ms['fp32'] / value:.2f}")


def compare_stage_order(net: torch.nn.Module, batch: TensorDict, args: argparse.Namespace) -> None:
    """ms/update and ms/frame of the image branch as built (pool, then ReLU) against the table's order."""
    nets = {"table order": copy.deepcopy(net), "pool first": copy.deepcopy(net)}
    encoder = nets["table order"].module.encoder
    encoder.image_branch = table_order(encoder.image_branch)
    learners = {name: make_learner("eddqn", n, config=LearnerConfig(batch_size=args.batch_size))
                for name, n in nets.items()}
    runners = {name: (lambda lr=lr: timed(lambda b: lr.update(b.clone(False)), batch, args.updates))
               for name, lr in learners.items()}
    for run in runners.values():
        run()  # warm-up
    precision = next(iter(learners.values())).precision
    print(f"\nstage order, update ({precision}), batch {args.batch_size}, {torch.get_num_threads()} threads")
    ms = alternate(runners, args.rounds, "update", args.updates)
    frame = synthetic_batch(1, args.seed).exclude("next")
    # the learners' own networks (channels_last where make_learner set it)
    actors = {name: acting_runner(n.eval(), precision, frame, args.frames) for name, n in nets.items()}
    for run in actors.values():
        run()
    print(f"stage order, acting, one frame, {args.frames} frames per round")
    frame_ms = alternate(actors, args.rounds, "frame", args.frames)
    base, base_frame = ms["table order"], frame_ms["table order"]
    for name in nets:
        print(f"{name:12s} {ms[name]:7.1f} ms/update (x{base / ms[name]:.2f})  {frame_ms[name]:6.2f} ms/frame "
              f"(x{base_frame / frame_ms[name]:.2f})")


def compare_torchrl_and_plain(
    net: torch.nn.Module, batch: TensorDict, config: LearnerConfig, args: argparse.Namespace
) -> None:
    """updates/s of ``make_learner("eddqn").update`` against the torch-only `ReferenceUpdate`, alternating rounds."""
    plain = ReferenceUpdate(copy.deepcopy(net.module), config, "eddqn")
    learner = make_learner("eddqn", net, config=config)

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


def compare_replays(args: argparse.Namespace, size: int = 20_000) -> None:
    """ms per mini-batch of a full uniform and a full prioritised replay of `size` map-only transitions."""
    from pipeline.training.replay import make_replay_buffer

    data = synthetic_batch(size, args.seed, image=False)
    defaults = LearnerConfig()  # the option's own alpha and starting beta
    replays = {"uniform": make_replay_buffer(size, args.batch_size),
               "prioritized": make_replay_buffer(size, args.batch_size,
                                                 priority=(defaults.priority_alpha, defaults.priority_beta))}
    for replay in replays.values():
        replay.extend(data)
    errors = torch.rand(args.batch_size, 1)

    def runner(replay) -> Callable[[], float]:
        def run() -> float:
            start = time.perf_counter()
            for _ in range(args.updates * 20):
                batch = replay.sample()
                batch.set("td_error", errors)
                replay.update_tensordict_priority(batch)
            return time.perf_counter() - start
        return run

    print(f"replay memory of {size} transitions, mini-batches of {args.batch_size} (sample + priority update):")
    ms = alternate({name: runner(r) for name, r in replays.items()}, args.rounds, "batch", args.updates * 20)
    print(f"prioritized / uniform: {ms['prioritized'] / ms['uniform']:.2f}x, "
          f"{ms['prioritized'] - ms['uniform']:.2f} ms more per mini-batch")


def gemm_rate(sizes: tuple[int, ...] = (512, 1024, 2048), repeats: int = 3) -> float:
    """Best fp32 GFLOP/s of a square matrix product over `sizes` on torch's current threads."""
    best = 0.0
    for n in sizes:
        a, b = torch.randn(n, n), torch.randn(n, n)
        a @ b  # warm-up
        start = time.perf_counter()
        for _ in range(repeats):
            a @ b
        best = max(best, 2 * n**3 * repeats / (time.perf_counter() - start) / 1e9)
    return best


class _GlobalOnly:
    """FlopCounterMode's module tracker reduced to its "Global" total."""

    parents = {"Global"}

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        return None


def compare_roofline(args: argparse.Namespace) -> None:
    """The main job's fp32 update against FLOPs ÷ the machine's GEMM rate, with the time of each phase."""
    from torch.utils.flop_counter import FlopCounterMode

    learner = make_learner("ddqn", make_q_network("ddqn", network=NetworkConfig()),
                           config=LearnerConfig(batch_size=args.batch_size, precision="fp32"))
    batch = synthetic_batch(args.batch_size, args.seed)
    counter = FlopCounterMode(display=False)
    counter.mod_tracker = _GlobalOnly()  # torch's module tracker calls bool() on TensorDictParams, which refuse it
    with counter:
        learner.update(batch.clone(False))
    gflop = counter.get_total_flops() / 1e9
    phases = dict.fromkeys(("loss forward", "backward", "adam", "target copy"), 0.0)

    def update_by_phase(b: TensorDict) -> None:  # Learner.update's four lines, each timed
        marks = [time.perf_counter()]
        loss = learner.loss(b)["loss"]
        marks.append(time.perf_counter())
        learner.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        marks.append(time.perf_counter())
        learner.optimizer.step()
        marks.append(time.perf_counter())
        learner.target_updater.step()
        marks.append(time.perf_counter())
        for name, t0, t1 in zip(phases, marks, marks[1:]):
            phases[name] += t1 - t0

    timed(lambda b: update_by_phase(b.clone(False)), batch, 2)  # warm-up
    phases.update(dict.fromkeys(phases, 0.0))
    rates, updates = [], 0.0
    print(f"\nroofline: main job's update (ddqn, default network, fp32), batch {args.batch_size}, "
          f"{torch.get_num_threads()} threads, {gflop:.2f} GFLOP per update")
    for r in range(args.rounds):
        seconds = timed(lambda b: update_by_phase(b.clone(False)), batch, args.updates)
        updates += seconds
        rates.append(gemm_rate())
        print(f"  round {r}: {1e3 * seconds / args.updates:6.1f} ms/update, GEMM {rates[-1]:6.1f} GFLOP/s")
    n = args.rounds * args.updates
    ms, rate = 1e3 * updates / n, max(rates)
    roof = gflop / rate * 1e3
    print("  phases: " + ", ".join(f"{k} {1e3 * v / n:.1f} ms" for k, v in phases.items()))
    print(f"update {ms:.1f} ms, roofline {roof:.1f} ms ({gflop:.2f} GFLOP at {rate:.1f} GFLOP/s): "
          f"ratio {ms / roof:.2f} (goal <= 1.3)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--updates", type=int, default=5, help="updates per path per round")
    parser.add_argument("--threads", type=int, default=None, help="torch intra-op threads (default: torch's)")
    parser.add_argument("--frames", type=int, default=50, help="acting forwards per variant per round")
    parser.add_argument("--part", choices=("all", "torchrl", "precision", "order", "replay", "roofline"), default="all")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    config = LearnerConfig(batch_size=args.batch_size, precision="fp32")  # the plain loop is fp32

    net = make_q_network("eddqn")
    batch = synthetic_batch(args.batch_size, args.seed)
    if args.part in ("all", "torchrl"):
        compare_torchrl_and_plain(copy.deepcopy(net), batch, config, args)
    if args.part in ("all", "precision"):
        compare_precisions(net, batch, args)
        compare_acting(net, args)
    if args.part in ("all", "order"):
        compare_stage_order(net, batch, args)
    if args.part in ("all", "replay"):
        compare_replays(args)
    if args.part in ("all", "roofline"):
        compare_roofline(args)


if __name__ == "__main__":
    main()
