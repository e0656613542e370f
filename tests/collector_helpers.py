"""Helpers for the collector tests: a small forest, a policy on the EDDQN network, and env factories that fail on
purpose inside worker processes (the main process's probe envs, which TorchRL builds to learn the batch layout,
are left alone)."""

from __future__ import annotations

import os
import signal
import socket
import threading
import time
from dataclasses import dataclass, field, replace

import torch
from tensordict import TensorDict
from torchrl.envs import Transform

from envs import EnvConfig
from envs.factory import EnvFactory
from modules import NetworkConfig, make_policy, make_q_network
from pipeline.collection.collector_guard import Backend
from pipeline.collection.worker_env import worker_seed

SMALL = EnvConfig(mission_distance=30, view_distance=10, max_steps=8)


def small_factory() -> EnvFactory:
    return EnvFactory(SMALL)


def q_policy(seed: int = 0):
    """The EDDQN Q-network and its ε-greedy acting policy (training setting), with seeded initial weights; without
    the plan prior, so that its Q-values are the head's (`mark_weights`)."""
    torch.manual_seed(seed)
    net = make_q_network("eddqn", network=NetworkConfig(plan_prior=False))
    # unmasked, so that every action_value shows the weights a worker acts with (a masked greedy writes the
    # dtype's lowest value for invalid moves)
    return net, make_policy(net, epsilon=0.1, greedy_masked=False)


def mark_weights(net: torch.nn.Module, values=(1.0, 2.0, 3.0, 4.0)) -> torch.Tensor:
    """Make every Q-value the constant `values` (zero head weights, bias = values): visible in `action_value`."""
    head = net.module.head
    with torch.no_grad():
        head.weight.zero_()
        head.bias.copy_(torch.tensor(values))
    return torch.tensor(values)


class FailAfter(Transform):
    """Raises (or SIGKILLs its own process, or hangs) on the step after `steps` steps."""

    def __init__(self, steps: int, kill: bool = False, hang: bool = False) -> None:
        super().__init__()
        self.steps, self.kill, self.hang, self.count = steps, kill, hang, 0

    def _step(self, tensordict, next_tensordict):
        self.count += 1
        if self.count > self.steps:
            if self.kill:
                os.kill(os.getpid(), signal.SIGKILL)
            if self.hang:
                time.sleep(3600)
            raise RuntimeError(f"simulated env failure after {self.steps} steps")
        return next_tensordict


def _here() -> tuple[str, int]:
    return socket.gethostname(), os.getpid()


@dataclass(frozen=True)
class FailingFactory:
    """`factory`'s env, which fails after `steps` steps in worker `worker` (of a run seeded with `seed`); with
    `on_build` (and `kill` or `hang`), the worker is SIGKILLed, or hangs, while it builds its env instead.

    The worker is recognised by torch's seed, which `WorkerEnvFactory` sets to `worker_seed(seed, worker)` before it
    calls the factory; envs built in this process (TorchRL's probes) never fail.
    """

    factory: EnvFactory
    steps: int
    kill: bool = False
    hang: bool = False
    worker: int = 1
    seed: int = 0
    home: tuple[str, int] = field(default_factory=_here)
    on_build: bool = False

    def __call__(self):
        target = _here() != tuple(self.home) and torch.initial_seed() == worker_seed(self.seed, self.worker)
        if target and self.on_build and self.kill:
            os.kill(os.getpid(), signal.SIGKILL)
        if target and self.on_build and self.hang:
            time.sleep(3600)
        env = self.factory()
        if target:
            env.append_transform(FailAfter(self.steps, self.kill, self.hang))
        return env

    # EnvFactory's interface, so that it can stand in for one in the training loop
    @property
    def env(self):
        return self.factory.env

    def with_env(self, **changes):
        return replace(self, factory=self.factory.with_env(**changes))


# --- backends without processes, for the guard's own tests ---------------------------------------------------
class FakeBackend(Backend):
    kind = "fake"

    def __init__(self, hang_after: int | None = None, die_after: int | None = None) -> None:
        self.hang_after, self.die_after = hang_after, die_after
        self.sent: list = []
        self.produced = 0
        self.killed = threading.Event()

    def batches(self):
        while True:
            if self.hang_after is not None and self.produced >= self.hang_after:
                self.killed.wait(60)
                return
            self.produced += 1
            yield TensorDict({"x": torch.full((4,), float(self.produced))}, [4])

    def send_weights(self, weights):
        self.sent.append(weights.clone())

    def failures(self, fresh=False):
        if self.die_after is not None and self.produced > self.die_after:
            return ["worker 0 died: killed by signal SIGKILL"]
        return []

    def close(self):
        pass

    def kill(self):
        self.killed.set()


class StuckStartBackend(FakeBackend):
    """A backend whose start-up never returns on its own (a rendezvous that waits for a worker that never comes)."""

    def __init__(self) -> None:
        super().__init__()
        self.release = threading.Event()

    def start(self):
        self.release.wait(60)
