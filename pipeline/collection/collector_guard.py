"""Collectors with worker processes, behind one guard: every call that waits on the workers has a deadline, a worker
that dies ends the run with one line naming the worker and the cause, and the workers are torn down without hanging.

TorchRL's collectors wait on their workers without bounds in several places (in 0.15: a torch.distributed
`update_policy_weights_` whose weights do not match the workers' buffer waits for an acknowledgement forever; the
async distributed loop polls a dead worker's status forever). The guard runs each such call in a helper thread and
watches the workers from the main thread meanwhile, so none of these can stall the learner's process; at shutdown it
also closes what torchrl leaves open (a multiprocess collector's weight-sync queues, the async loop's wait on dead
ranks).

`GuardedCollector` also owns the weight-sync interval: the training loop may offer weights after every batch; they
are sent every `sync_every` batches, as the learner's policy weights (a network's weights, as the loop passes them,
are copied into the acting policy first).
"""

from __future__ import annotations

import atexit
import multiprocessing.util  # noqa: F401 - its exit handler (joining child processes) must be registered before ours
import os
import shutil
import signal
import tempfile
import threading
import time
import weakref
from collections.abc import Callable, Iterator
from typing import Any

from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn

from pipeline.collection.worker_env import WorkerEnvFactory, one_line, read_report, worker_seed
from pipeline.run_errors import CollectorError  # noqa: F401  (raised here; re-exported)

POLL_S = 0.2  # how often the main thread looks at the workers while it waits
GRACE_S = 3.0  # after a call failed, how long to wait for a dying worker's exit code to show (local processes)


_LIVE: weakref.WeakSet = weakref.WeakSet()  # guards not shut down yet
_STRANDED: list[threading.Thread] = []  # helper threads given up on at a deadline, possibly still inside TorchRL


def stranded_threads() -> list[threading.Thread]:
    """Helper threads a deadline gave up on that are still running (e.g. inside TorchRL's torch.distributed
    start-up: a TCPStore or gloo rendezvous). The interpreter's normal exit destroys the C++ threads under them,
    which ends the process with SIGABRT ("terminate called without an active exception") instead of its exit
    status; `pipeline.cli.command_line.end_process` ends such a process with `os._exit` instead."""
    return [thread for thread in _STRANDED if thread.is_alive()]


@atexit.register
def _tear_down_at_exit() -> None:
    """A run that ends on an exception elsewhere (the learner's, a KeyboardInterrupt) never shuts its collector
    down; multiprocessing's exit handler would then wait for the torch.distributed ranks forever (they are not
    daemonic), and a weight-sync scheme's `__del__` can block. atexit runs this first (handlers run last-in,
    first-out)."""
    for guard in list(_LIVE):
        guard._abandon()


def exit_cause(exitcode: int | None) -> str:
    if exitcode is None:
        return "still running"
    if exitcode < 0:
        try:
            return f"killed by signal {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"killed by signal {-exitcode}"
    return f"exited with code {exitcode}"


def worker_failure(worker: int, report_dir: str | None, exitcode: int | None) -> str:
    """`"worker 1 failed: its env raised RuntimeError: ..."` or `"worker 1 died: killed by signal SIGKILL"`."""
    report = read_report(report_dir, worker)
    if report is not None:
        return f"worker {worker} failed: its env raised {report}"
    return f"worker {worker} died: {exit_cause(exitcode)}"


def local_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def worker_factories(env_factory: Callable, workers: int, seed: int, report_dir: str | None,
                     torch_threads: int | None = None) -> list[WorkerEnvFactory]:
    """One `WorkerEnvFactory` per worker; torch in each worker gets `torch_threads` threads (default: this
    machine's cores shared out among the workers, at least one each)."""
    threads = max(1, local_cores() // workers) if torch_threads is None else torch_threads
    return [WorkerEnvFactory(env_factory, i, worker_seed(seed, i), report_dir, threads) for i in range(workers)]


def construct_apart(cls: type, *args, **kwargs) -> Any:
    """An instance of `cls` whose `__init__` has not run yet, and the `__init__` call to run (in a guarded thread).

    Lets the guard look at the worker processes a collector has started while its constructor is still waiting for
    them (TorchRL's constructors rendezvous with their workers and would otherwise block without a bound).
    """
    obj = cls.__new__(cls)
    return obj, lambda: obj.__init__(*args, **kwargs)


class Backend:
    """What the guard needs from a kind of collector; subclasses wrap one TorchRL collector."""

    kind: str = "?"
    collector: Any = None
    grace_s: float = GRACE_S  # after a failed call, how long a worker's death may take to become visible
    grace_poll_s: float = POLL_S
    report_dir: str | None = None  # where the workers leave a note on why they died (removed at close)

    def prepare(self) -> None:
        """Anything that must happen in the main thread, before `start` (which runs in a helper thread)."""

    def start(self) -> None:
        """Build the TorchRL collector (blocking until its workers are up)."""

    def batches(self) -> Iterator[TensorDictBase]:
        return iter(self.collector)

    def send_weights(self, weights: TensorDictBase) -> None:
        self.collector.update_policy_weights_(weights)

    def failures(self, fresh: bool = False) -> list[str]:
        """One entry per worker known to have died, each naming the worker and the cause (`fresh`: do not rely on
        a recent answer, where asking is rate-limited)."""
        return []

    def close(self) -> None:
        """Graceful shutdown (the guard bounds it and falls back to `kill`)."""
        try:
            self.collector.shutdown()
        finally:
            shutdown_schemes(self.collector)
            if self.report_dir is not None:
                shutil.rmtree(self.report_dir, ignore_errors=True)

    def kill(self) -> None:
        """Forced teardown of every worker; must return promptly."""


class GuardedCollector:
    """Iterate, sync weights and shut down a `Backend`'s collector with deadlines (see the module docstring)."""

    def __init__(self, backend: Backend, policy: TensorDictModuleBase, *, sync_every: int = 1,
                 timeout_s: float = 300.0) -> None:
        self.backend = backend
        self.kind = backend.kind
        self.policy = policy
        self.sync_every = sync_every
        self.timeout_s = timeout_s
        self.batches = 0
        self.weight_syncs = 0
        self._synced_at: int | None = None
        self._error: CollectorError | None = None
        self._closed = False
        self._iterator: Iterator[TensorDictBase] | None = None
        _LIVE.add(self)
        backend.prepare()
        self._call(backend.start, "starting the workers")

    # --- the loop's side --------------------------------------------------------------------------------------
    def __iter__(self) -> Iterator[TensorDictBase]:
        while True:
            if self._iterator is None:
                self._iterator = self._call(self.backend.batches, "starting collection")
            batch = self._call(lambda: next(self._iterator, None), "waiting for a batch")
            if batch is None:
                return
            self.batches += 1
            yield batch

    def update_policy_weights_(self, weights: TensorDictBase | nn.Module | None = None, *,
                               force: bool = False) -> bool:
        """Send the learner's weights if `sync_every` batches have passed since the last sync (or `force`).

        `weights` may be the acting policy's, or those of one of its modules (the Q-network, as the training loop
        passes them); None sends the policy's current weights. Returns whether weights were sent.
        """
        if self._error is not None:
            raise self._error
        due = self._synced_at is None or self.batches - self._synced_at >= self.sync_every
        if not (due or force):
            return False
        payload = self._policy_weights(weights)
        self._call(lambda: self.backend.send_weights(payload), "sending weights to the workers")
        self._synced_at = self.batches
        self.weight_syncs += 1
        return True

    def shutdown(self, timeout: float | None = None) -> None:
        if self._closed:
            return
        self._closed = True
        _LIVE.discard(self)
        if self._error is not None:
            return  # torn down when the error was raised
        try:
            self._call(self.backend.close, "shutting down", timeout=timeout or min(self.timeout_s, 60.0),
                       watch=False)
        except CollectorError:
            pass  # killed by _call; nothing left to wait for

    def __enter__(self) -> GuardedCollector:
        return self

    def __exit__(self, *exc) -> None:
        self.shutdown()

    # --- internals --------------------------------------------------------------------------------------------
    def _policy_weights(self, weights: TensorDictBase | nn.Module | None) -> TensorDictBase:
        full = TensorDict.from_module(self.policy).data
        if weights is None:
            return full
        if isinstance(weights, nn.Module):
            weights = TensorDict.from_module(weights)
        weights = weights.data.to("cpu")
        keys = set(weights.keys(True, True))
        if keys == set(full.keys(True, True)):
            return weights
        for module in self.policy.modules():
            local = TensorDict.from_module(module).data
            if set(local.keys(True, True)) == keys:
                local.update_(weights)  # into the acting policy (a no-op where it shares the learner's tensors)
                return full
        raise ValueError("the weights to send match neither the acting policy nor any of its modules")

    def _call(self, fn: Callable[[], Any], what: str, *, timeout: float | None = None, watch: bool = True) -> Any:
        """Run `fn` in a daemon thread; raise CollectorError (after killing the workers) if a worker dies, if `fn`
        raises, or if it takes longer than the timeout."""
        if self._error is not None:
            raise self._error
        timeout = self.timeout_s if timeout is None else timeout
        box: dict[str, Any] = {}

        def run() -> None:
            try:
                box["value"] = fn()
            except BaseException as err:  # noqa: B036 - handed to the main thread
                box["error"] = err

        thread = threading.Thread(target=run, name=f"canopy-{self.kind}-collector", daemon=True)
        deadline = time.monotonic() + timeout
        thread.start()
        while thread.is_alive():
            thread.join(POLL_S)
            if watch and thread.is_alive():
                dead = self.backend.failures()
                if dead:
                    self._fail("; ".join(dead))
            if thread.is_alive() and time.monotonic() > deadline:
                _STRANDED.append(thread)
                dead = self.backend.failures()
                self._fail("; ".join(dead) if dead else
                           f"{what} took longer than collector.timeout_s={timeout:g} s (a worker may be stuck)")
        if watch and "error" not in box:
            dead = self.backend.failures()  # also between calls that returned: async kinds go on without a worker
            if dead:
                self._fail("; ".join(dead))
        if "error" in box:
            err = box["error"]
            dead = self.backend.failures(fresh=True) if watch else []
            until = time.monotonic() + (self.backend.grace_s if watch else 0.0)
            while not dead and time.monotonic() < until:
                time.sleep(self.backend.grace_poll_s)
                dead = self.backend.failures(fresh=True)
            self._fail("; ".join(dead) if dead else f"{what} failed: {one_line(err)}", cause=err)
        return box.get("value")

    def _fail(self, message: str, cause: BaseException | None = None) -> None:
        error = CollectorError(f"collector={self.kind}: {message}".replace("\n", " "))
        self._error = error
        self._abandon()
        raise error from cause

    def _abandon(self) -> None:
        """Kill the workers (bounded) and mark the collector closed."""
        self._closed = True
        _LIVE.discard(self)
        killer = threading.Thread(target=self._kill_quietly, daemon=True)
        killer.start()
        killer.join(30.0)

    def _kill_quietly(self) -> None:
        try:
            self.backend.kill()
        except Exception:  # noqa: BLE001 - best effort, the error being raised is the one that matters
            pass


def shutdown_schemes(collector: Any) -> None:
    """Shut a collector's weight-sync schemes down now: torchrl 0.15's `MultiCollector.shutdown` leaves them (and
    their multiprocessing queues, a feeder thread each) open until the collector is garbage-collected
    (tests/test_collectors.py, `queue_threads_left`)."""
    for scheme in list((getattr(collector, "_weight_sync_schemes", None) or {}).values()):
        try:
            scheme.shutdown()
        except Exception:  # noqa: BLE001
            pass


class MultiProcessBackend(Backend):
    """`MultiSyncCollector` / `MultiAsyncCollector`: N worker processes on this machine."""

    def __init__(self, kind: str, env_factory: Callable, policy: TensorDictModuleBase, *, frames_per_batch: int,
                 workers: int, seed: int) -> None:
        self.kind = kind
        self.report_dir = tempfile.mkdtemp(prefix="canopy-workers-")
        self._args = (worker_factories(env_factory, workers, seed, self.report_dir), policy)
        self._frames_per_batch = frames_per_batch

    def start(self) -> None:
        from torchrl.collectors import MultiAsyncCollector, MultiSyncCollector
        from torchrl.weight_update import SharedMemWeightSyncScheme

        cls = MultiSyncCollector if self.kind == "multi_sync" else MultiAsyncCollector
        # atomic: workers keep their own copy and see new weights only when they are sent (every sync_every)
        self.collector, init = construct_apart(
            cls, *self._args, frames_per_batch=self._frames_per_batch, total_frames=-1, device="cpu",
            storing_device="cpu", weight_sync_schemes={"policy": SharedMemWeightSyncScheme(atomic=True)})
        init()

    def _procs(self) -> list:
        return list(getattr(self.collector, "procs", None) or [])

    def failures(self, fresh: bool = False) -> list[str]:
        return [worker_failure(i, self.report_dir, p.exitcode) for i, p in enumerate(self._procs())
                if p.exitcode is not None]

    def kill(self) -> None:
        for proc in self._procs():
            if proc.exitcode is None:
                proc.kill()
        for proc in self._procs():
            proc.join(5.0)
        try:
            self.collector.shutdown(timeout=5.0, raise_on_error=False)
        except Exception:  # noqa: BLE001
            pass
        shutdown_schemes(self.collector)
        shutil.rmtree(self.report_dir, ignore_errors=True)


__all__ = ["Backend", "CollectorError", "GuardedCollector", "MultiProcessBackend", "stranded_threads"]
