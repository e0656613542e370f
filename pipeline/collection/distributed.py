"""Collection on many machines: TorchRL's `DistributedCollector` (torch.distributed; local processes or Slurm jobs)
and `RayCollector` (a Ray cluster or a local Ray), each behind `GuardedCollector` (collector_guard.py).

The learner, the replay buffer and checkpoints stay in the main process; workers hold one env each (built by a
`WorkerEnvFactory`, seeded from the run's seed) and a copy of the acting policy that receives the learner's weights.
See docs/distributed.md for the commands.
"""

from __future__ import annotations

import importlib.util
import math
import os
import shutil
import socket
import tempfile
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.collectors import Collector

from pipeline.collection.collector_guard import (
    Backend,
    construct_apart,
    shutdown_schemes,
    worker_factories,
    worker_failure,
)
from pipeline.collection.worker_env import one_line, read_report

# TorchRL 0.15's DistributedCollector iterates `while total_frames < self.total_frames` (collectors/distributed/
# generic.py, `_iterator_dist`), so -1 ("endless" in its docstring) yields nothing; an unreachable count makes it
# endless. RayCollector's iterators loop the same way, but RayBackend gathers from the actors itself and never
# runs them: for Ray the count only has to be valid.
ENDLESS = 2**62
LAUNCHERS = ("mp", "submitit")
BACKENDS = ("gloo", "mpi", "nccl", "ucc")
SLURM_CHECK_S = 10.0  # how often a Slurm job's state is queried while waiting


def has_ray() -> bool:
    return importlib.util.find_spec("ray") is not None


def has_submitit() -> bool:
    return importlib.util.find_spec("submitit") is not None


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("", 0))
        return int(s.getsockname()[1])


class DistributedBackend(Backend):
    """`torchrl.collectors.distributed.DistributedCollector`: one torch.distributed rank per worker (rank 0 is here).

    `launcher="mp"` starts the ranks as processes on this machine, talking over loopback; `"submitit"` submits one
    Slurm job per worker (the ranks connect back to this machine's address, so run the main process on a node the
    jobs can reach). `sync=True` stacks one slice from every worker per batch (lock-step, reproducible for a seed);
    `sync=False` hands over whichever worker's batch is ready first.
    """

    kind = "distributed"

    def __init__(self, env_factory: Callable, policy: TensorDictModuleBase, *, frames_per_batch: int, workers: int,
                 seed: int, sync: bool, launcher: str, backend: str, tcp_port: int | None,
                 slurm: dict[str, Any]) -> None:
        self.launcher = launcher
        if launcher == "mp":
            self.report_dir = tempfile.mkdtemp(prefix="canopy-workers-")
        else:  # Slurm jobs write next to TorchRL's submitit logs (./log_test), on the shared file system
            path = Path("log_test") / f"canopy-workers-{uuid.uuid4().hex[:8]}"
            path.mkdir(parents=True, exist_ok=True)
            self.report_dir = str(path.resolve())
        # a Slurm job has its own cores: torch gets the job's CPUs; local ranks share this machine's
        threads = max(1, int(slurm.get("slurm_cpus_per_task", 1))) if launcher != "mp" else None
        self.factories = worker_factories(env_factory, workers, seed, self.report_dir, threads)
        self.policy = policy
        self.kwargs = dict(frames_per_batch=frames_per_batch, total_frames=ENDLESS, sync=sync, launcher=launcher,
                           backend=backend, slurm_kwargs=dict(slurm),
                           collector_kwargs=dict(device="cpu", storing_device="cpu"))
        self.tcp_port = tcp_port
        if launcher != "mp":  # Slurm's accounting can take a while to report a job that ended
            self.grace_s, self.grace_poll_s = 30.0, 2.0
        self._job_states: dict[int, tuple[bool, str]] = {}  # worker: (its env raised, what to say)
        self._checked_at = 0.0

    def start(self) -> None:
        from torchrl.collectors.distributed import DistributedCollector

        port = self.tcp_port if self.tcp_port is not None else free_port()
        self.collector, init = construct_apart(DistributedCollector, self.factories, self.policy, tcp_port=port,
                                               **self.kwargs)
        init()
        if not self.kwargs["sync"]:
            self.collector._store = PoliteStore(self.collector._store)

    def _jobs(self) -> list:
        return list(getattr(self.collector, "jobs", None) or [])

    def failures(self, fresh: bool = False) -> list[str]:
        if self.launcher == "mp":
            return [worker_failure(i, self.report_dir, job.exitcode) for i, job in enumerate(self._jobs())
                    if job.exitcode is not None]
        now = time.monotonic()
        if fresh or now - self._checked_at >= SLURM_CHECK_S:  # each query goes to the Slurm controller
            self._checked_at = now
            for i, job in enumerate(self._jobs()):
                if i in self._job_states:
                    continue
                # a note on disk names a dying worker before its job is seen done (the note is written first)
                report = read_report(self.report_dir, i)
                if report is not None:
                    self._job_states[i] = (True, f"worker {i} (Slurm job {job.job_id}) failed: its env raised {report}")
                elif job.done():
                    self._job_states[i] = (False, self._slurm_cause(i, job))
        # a worker whose env raised is the cause; the others' jobs may end because of it (their peer left the
        # process group), so the causes come first
        order = sorted(self._job_states, key=lambda i: (not self._job_states[i][0], i))
        return [self._job_states[i][1] for i in order]

    def _slurm_cause(self, worker: int, job: Any) -> str:
        """Why a finished job without a failure note ended: submitit's exception, or the Slurm state."""
        try:
            err = job.exception()
        except Exception as query_error:  # noqa: BLE001
            err = query_error
        text = "" if err is None else str(err)
        if err is None or "has not produced any output" in text:  # killed, cancelled, timed out, node lost
            cause = f"the job ended without a result (Slurm state {_quietly_get(lambda: job.state)})"
        else:  # submitit's FailedJobError carries the job's traceback: its last line is the job's own exception
            lines = [line.strip() for line in text.strip().splitlines() if line.strip()]
            cause = lines[-1][:300] if len(lines) > 1 else one_line(err)
        return f"worker {worker} (Slurm job {job.job_id}) died: {cause}"

    def kill(self) -> None:
        jobs = self._jobs()
        for job in jobs:
            try:
                if self.launcher == "mp":
                    if job.exitcode is None:
                        job.kill()
                else:
                    job.cancel(check=False)
            except Exception:  # noqa: BLE001
                pass
        if self.launcher == "mp":
            for job in jobs:
                job.join(5.0)
        if not self.kwargs["sync"]:
            _bounded(lambda: self._release_waiters(len(jobs)), 2.0)
        shutdown_schemes(self.collector)
        _bounded(torch.distributed.destroy_process_group if torch.distributed.is_initialized() else None, 5.0)
        shutil.rmtree(self.report_dir, ignore_errors=True)

    def _release_waiters(self, workers: int) -> None:
        """The async loop polls each rank's status in the store until one says "done"; dead ranks never will."""
        store = getattr(self.collector, "_store", None)
        if store is None:
            return
        for rank in range(1, workers + 1):
            try:
                store.set(f"NODE_{rank}_status", b"done")
            except Exception:  # noqa: BLE001
                pass


class PoliteStore:
    """The collector's TCPStore, seen by its async loop: that loop asks every rank "done yet?" back to back until
    one is, which keeps a core of the learner's machine busy; a "not yet" here costs half a millisecond of sleep."""

    def __init__(self, store: Any) -> None:
        self._store = store

    def get(self, key: str) -> bytes:
        value = self._store.get(key)
        if key.endswith("_status") and value != b"done":
            time.sleep(0.0005)
        return value

    def __getattr__(self, name: str) -> Any:
        return getattr(self._store, name)


def _bounded(fn: Callable[[], Any] | None, timeout: float) -> None:
    if fn is None:
        return
    thread = threading.Thread(target=lambda: _quietly(fn), daemon=True)
    thread.start()
    thread.join(timeout)


def _quietly_get(fn: Callable[[], Any]) -> Any:
    try:
        return fn()
    except Exception as err:  # noqa: BLE001
        return f"unknown: {one_line(err)}"


def _quietly(fn: Callable[[], Any]) -> None:
    try:
        fn()
    except Exception:  # noqa: BLE001
        pass


class RayWorkerCollector(Collector):
    """TorchRL's `Collector`, as each Ray actor runs it, that is always truthy.

    RayCollector builds its remote collectors with `total_frames=-1`, and torchrl 0.15's `BaseCollector.__len__`
    raises `RuntimeError("Non-terminating collectors do not have a length")` for one, so `bool()` of it raises
    (Python falls back to `__len__`). Ray tests the actor's truth while it stores a failed task's exception, and
    that error kills the actor and loses the cause (tests/test_collectors.py,
    test_ray_worker_whose_env_raises_is_named_with_its_cause).
    """

    def __bool__(self) -> bool:
        return True


class RayBackend(Backend):
    """`torchrl.collectors.distributed.RayCollector`: one Ray actor per worker, on a cluster or a local Ray.

    RayCollector builds the actors and carries the weights (its Ray weight-sync scheme); batches are gathered here,
    from the actors' `next()`, so that a failed call is known by the worker it came from.
    """

    kind = "ray"

    def __init__(self, env_factory: Callable, policy: TensorDictModuleBase, *, frames_per_batch: int, workers: int,
                 seed: int, sync: bool, address: str | None, cpus_per_worker: float, log_to_driver: bool,
                 working_dir: str | None) -> None:
        self.factories = worker_factories(env_factory, workers, seed, report_dir=None,
                                          torch_threads=max(1, int(cpus_per_worker)))
        self.policy = policy
        self.sync = sync
        self.frames_per_batch = frames_per_batch
        self.workers = workers
        self.cpus_per_worker = int(cpus_per_worker) if float(cpus_per_worker).is_integer() else float(cpus_per_worker)
        init: dict[str, Any] = dict(address=address, include_dashboard=False, log_to_driver=log_to_driver,
                                    ignore_reinit_error=True, logging_level="warning")
        if address is None:  # a local Ray: enough CPUs for every worker even where it oversubscribes the machine
            init["num_cpus"] = max(os.cpu_count() or 1, math.ceil(workers * cpus_per_worker))
        if working_dir is not None:
            init["runtime_env"] = {"working_dir": str(working_dir), "excludes": ["runs/", ".git/", ".venv/"]}
        self.ray_init = init
        self.owns_ray = False
        self._failed: dict[int, str] = {}
        self._stop = threading.Event()

    def prepare(self) -> None:
        """Connect to (or start) Ray from the main thread: a local Ray's daemons are started with a parent-death
        signal tied to the calling thread, so a Ray started from the guard's short-lived helper thread would die
        with it."""
        import ray

        if not ray.is_initialized():
            ray.init(**self.ray_init)
            self.owns_ray = True

    def start(self) -> None:
        from torchrl.collectors.distributed import RayCollector

        self.collector, init = construct_apart(
            RayCollector, self.factories, self.policy, frames_per_batch=self.frames_per_batch, total_frames=ENDLESS,
            sync=self.sync, ray_init_config=self.ray_init, remote_configs={"num_cpus": self.cpus_per_worker},
            collector_class=RayWorkerCollector, collector_kwargs=dict(device="cpu", storing_device="cpu"))
        init()  # its weight-sync scheme connects on the first update (the loop's first sync), as TorchRL sets it up

    def batches(self) -> Iterator[TensorDictBase]:
        actors = self.collector.remote_collectors
        if self.sync:
            while not self._stop.is_set():
                parts = self._gather({actor.next.remote(): i for i, actor in enumerate(actors)})
                if parts is None:
                    return
                yield torch.stack([parts[i] for i in range(len(actors))])
            return
        pending = {actor.next.remote(): i for i, actor in enumerate(actors)}
        while not self._stop.is_set():
            ready = self._wait(pending)
            if ready is None:
                return
            worker = pending.pop(ready)
            batch = self._get(ready, worker)
            yield batch
            pending[actors[worker].next.remote()] = worker

    def _wait(self, pending: dict) -> Any:
        import ray

        while not self._stop.is_set():
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
            if ready:
                return ready[0]
        return None

    def _gather(self, pending: dict) -> dict[int, TensorDictBase] | None:
        parts: dict[int, TensorDictBase] = {}
        while pending:
            ready = self._wait(pending)
            if ready is None:
                return None
            worker = pending.pop(ready)
            parts[worker] = self._get(ready, worker)
        return parts

    def _get(self, ref: Any, worker: int) -> TensorDictBase:
        import ray
        from ray.exceptions import RayActorError, RayTaskError

        try:
            return ray.get(ref)
        except RayTaskError as err:
            cause = err.cause if isinstance(getattr(err, "cause", None), BaseException) else err
            self._failed[worker] = f"worker {worker} failed: {one_line(cause)}"
            raise
        except RayActorError as err:
            self._failed[worker] = f"worker {worker} died: {one_line(err)}"
            raise

    def failures(self, fresh: bool = False) -> list[str]:
        return [self._failed[i] for i in sorted(self._failed)]

    def close(self) -> None:
        self._stop.set()
        try:
            self.collector.shutdown()
        finally:
            self._release_ray()

    def _release_ray(self) -> None:
        if self.owns_ray:
            import ray

            self.owns_ray = False
            _quietly(ray.shutdown)

    def kill(self) -> None:
        self._stop.set()
        collector = getattr(self, "collector", None)
        if collector is None:
            self._release_ray()
            return
        import ray

        for actor in list(getattr(collector, "_remote_collectors", None) or []):
            _quietly(lambda actor=actor: ray.kill(actor, no_restart=True))
        _quietly(collector.shutdown)
        self._release_ray()
