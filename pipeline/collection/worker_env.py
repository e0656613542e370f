"""The env factory each collector worker gets: its own seed from the run's, and a note left behind if its env raises.

Workers are separate processes (spawned, torch.distributed ranks, Slurm jobs or Ray actors), so the factory is a
frozen, picklable dataclass and everything stateful (the pybullet client, the episode generator, torch's generator)
is created or seeded inside the worker, when the collector there calls it.
"""

from __future__ import annotations

import os
import socket
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torchrl.envs import EnvBase

from envs.checks import check_int


def worker_seed(seed: int, worker: int) -> int:
    """Worker `worker`'s seed: `SeedSequence(seed).spawn(n)[worker]`, the same for any worker count n >= worker + 1.

    Seeds of different workers are statistically independent (NumPy's spawn keys), and a run's seed fixes them all,
    so a run is reproducible for a given worker count.
    """
    check_int("seed", seed, 0)
    return int(np.random.SeedSequence(int(seed), spawn_key=(int(worker),)).generate_state(1)[0])


def _here() -> tuple[str, int]:
    return socket.gethostname(), os.getpid()


def report_path(report_dir: str | Path, worker: int) -> Path:
    return Path(report_dir) / f"worker-{worker}.txt"


def read_report(report_dir: str | Path | None, worker: int) -> str | None:
    """What worker `worker` reported before dying (`"RuntimeError: ..."`), or None."""
    if report_dir is None:
        return None
    try:
        text = report_path(report_dir, worker).read_text().strip()
    except OSError:
        return None
    return text or None


def one_line(err: BaseException, limit: int = 300) -> str:
    """`"RuntimeError: first line of the message"`, at most `limit` characters."""
    lines = str(err).strip().splitlines()
    text = f"{type(err).__name__}: {lines[0]}" if lines else type(err).__name__
    return text if len(text) <= limit else text[: limit - 1] + "…"


@dataclass(frozen=True)
class WorkerEnvFactory:
    """Builds worker `worker`'s env from `factory` and seeds it with `seed` (see `worker_seed`).

    In a worker process it also seeds torch's generator (the ε-draws), as TorchRL's multiprocess collectors do on
    `set_seed`, and sets torch's thread count to `torch_threads`; in the process that created the factory (where
    TorchRL builds a probe env to learn the batch layout) neither is touched, so the learner's random stream stays
    the run's.
    With `report_dir`, an exception raised by the env's step or reset is written to `worker-<i>.txt` there before it
    propagates, so the main process can name the cause when the worker dies.
    """

    factory: object  # a picklable callable returning an EnvBase (envs.factory.EnvFactory)
    worker: int
    seed: int
    report_dir: str | None = None
    torch_threads: int | None = 1
    home: tuple[str, int] = field(default_factory=_here)

    def __call__(self) -> EnvBase:
        in_worker = _here() != tuple(self.home)
        if in_worker:
            torch.manual_seed(self.seed)
            if self.torch_threads is not None:
                torch.set_num_threads(self.torch_threads)
        env = self.factory()
        env.set_seed(self.seed)
        if in_worker and self.report_dir is not None:
            self._report_failures(env)
        return env

    def _report_failures(self, env: EnvBase) -> None:
        path = report_path(self.report_dir, self.worker)

        def reporting(method):
            def call(*args, **kwargs):
                try:
                    return method(*args, **kwargs)
                except BaseException as err:
                    try:
                        path.write_text(one_line(err) + "\n")
                    except OSError:
                        pass
                    raise

            return call

        # Instance attributes shadow the class's methods: EnvBase.step/reset call self._step/self._reset.
        env._step = reporting(env._step)
        env._reset = reporting(env._reset)
