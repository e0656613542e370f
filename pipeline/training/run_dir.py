"""A run directory: resolved config, metrics.csv (one row per decision-map episode), summary.json, checkpoints, plots.

Reports read run directories, never live objects, so any run (local or distributed) can be tabulated again.

A run directory has one writer: the process that created or resumed it holds an OS lock on `<run>/.lock`
(`RunLock`, a POSIX record lock: the kernel drops it when the process exits, `kill -9` included, and tells a
second writer the owner's pid). A second writer is refused with one line and writes nothing; readers (missions,
traces, reports) never lock.
"""

from __future__ import annotations

import csv
import datetime as dt
import errno
import fcntl
import json
import os
import shutil
import struct
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path

METRIC_FIELDS = ("episode", "frames", "updates", "steps", "reward", "success", "streak", "loss", "q_mean",
                 "epsilon", "image_zero", "image_dq", "image_flip", "wall_time")
"""Columns of metrics.csv. Everything but `wall_time` is a function of the seed (see the determinism test).
``image_*`` are the latest probe of branch I (modules/image_effect.py; empty without it): the share of
its outputs that are zero, mean |ΔQ| ÷ the Q spread and the share of greedy moves changed when each replayed state's
frame is swapped for another's."""


class RunDirectoryBusy(ValueError):
    """Another live process writes into this run directory."""


LOCK_NAME = ".lock"
_HELD: dict[str, RunLock] = {}  # POSIX locks belong to the process: one RunLock per directory and process


class RunLock:
    """An exclusive lock on `<directory>/.lock`, held until `release` or the end of the process."""

    def __init__(self, directory: Path, fd: int) -> None:
        self.directory, self.fd = directory, fd

    @classmethod
    def acquire(cls, directory: Path, key: str) -> RunLock:
        real = os.path.realpath(directory)
        if real in _HELD:
            raise RunDirectoryBusy(f"{key}={str(directory)!r} is already in use by this process (pid {os.getpid()})")
        fd = os.open(directory / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            owner = _lock_owner(fd)
            os.close(fd)
            if err.errno not in (errno.EACCES, errno.EAGAIN):
                raise
            who = f"pid {owner}" if owner else "another process"
            raise RunDirectoryBusy(f"{key}={str(directory)!r} is in use by {who}, which is writing into it; wait for "
                                   "it to finish or stop it (nothing was changed)") from None
        lock = _HELD[real] = cls(directory, fd)
        return lock

    def release(self) -> None:
        if self.fd < 0:
            return
        try:
            fcntl.lockf(self.fd, fcntl.LOCK_UN)
        finally:
            os.close(self.fd)
            self.fd = -1
            _HELD.pop(os.path.realpath(self.directory), None)


def _lock_owner(fd: int) -> int | None:
    """The pid holding a conflicting lock on `fd` (fcntl F_GETLK), where the platform's struct flock is known."""
    if not sys.platform.startswith("linux"):
        return None
    layout = "hhqqi"  # struct flock: l_type, l_whence, l_start, l_len (64-bit off_t), l_pid
    try:
        reply = fcntl.fcntl(fd, fcntl.F_GETLK, struct.pack(layout + "4x", fcntl.F_WRLCK, os.SEEK_SET, 0, 0, 0))
    except OSError:
        return None
    kind, _, _, _, pid = struct.unpack(layout, reply[:struct.calcsize(layout)])
    return pid if kind != fcntl.F_UNLCK and pid > 0 else None


class RunDirectory:
    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self._lock: RunLock | None = None

    @classmethod
    def create(cls, root: str | os.PathLike, algo: str, seed: int, explicit: str | None = None,
               key: str = "run.dir") -> RunDirectory:
        """A new run directory, locked by this process; an explicit one must not hold a run already."""
        if explicit:
            run = cls(explicit)
            run.path.mkdir(parents=True, exist_ok=True)
            run.lock(key)
            if run.holds_run():
                run.release()
                hint = f"continue it with resume={explicit} or " if key == "run.dir" else ""
                raise ValueError(f"{key}={str(explicit)!r} already holds a run; {hint}choose another {key} "
                                 "(nothing was changed)")
            return run
        stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        Path(root).mkdir(parents=True, exist_ok=True)
        suffix = 0
        while True:  # mkdir without exist_ok: two runs started in the same second get two directories
            path = Path(root) / (f"{stamp}-{algo}-{seed}" + (f"-{suffix}" if suffix else ""))
            try:
                path.mkdir()
                break
            except FileExistsError:
                suffix += 1
        run = cls(path)
        run.lock(key)
        return run

    @classmethod
    def existing(cls, path: str | os.PathLike, key: str = "resume", lock: bool = False) -> RunDirectory:
        """An earlier run directory; `key` is the config key that named it, for the error. With `lock`, this
        process becomes its only writer (a resume)."""
        run = cls(path)
        if not (run.path / "config.yaml").is_file():
            raise ValueError(f"{key}={str(path)!r} is not a canopy run directory (no config.yaml in it)")
        if lock:
            run.lock(key)
        return run

    def lock(self, key: str = "run.dir") -> None:
        if self._lock is None:
            self._lock = RunLock.acquire(self.path, key)

    def release(self) -> None:
        """Give up the lock (the process's exit does it too)."""
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    def discard_if_unused(self) -> None:
        """Remove this directory when it holds nothing but what a start leaves (config, lock, logger folders): a
        run that failed before its first result leaves no litter."""
        scaffolding = {"config.yaml", LOCK_NAME, "wandb", "csv_logs", "tb_logs"}
        if self.path.is_dir() and {p.name for p in self.path.iterdir()} <= scaffolding:
            shutil.rmtree(self.path, ignore_errors=True)

    def holds_run(self) -> bool:
        return any((self.path / name).exists() for name in ("config.yaml", "metrics.csv", "checkpoint"))

    # --- files ----------------------------------------------------------------------------------------------
    @property
    def metrics_csv(self) -> Path:
        return self.path / "metrics.csv"

    @property
    def summary_json(self) -> Path:
        return self.path / "summary.json"

    @property
    def checkpoint_dir(self) -> Path:
        return self.path / "checkpoint"

    def write_config(self, text: str) -> None:
        atomic_write(self.path / "config.yaml", text)

    def append_metrics(self, rows: Iterable[Mapping]) -> None:
        rows = list(rows)
        if not rows:
            return
        new = not self.metrics_csv.exists()
        with open(self.metrics_csv, "a", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=METRIC_FIELDS)
            if new:
                writer.writeheader()
            writer.writerows({k: row[k] for k in METRIC_FIELDS} for row in rows)

    def read_metrics(self) -> list[dict]:
        if not self.metrics_csv.exists():
            return []
        with open(self.metrics_csv, newline="") as f:
            return list(csv.DictReader(f))

    def truncate_metrics(self, episodes: int) -> None:
        """Keep the first `episodes` rows: a resumed run replays what came after its last checkpoint."""
        rows = self.read_metrics()[:episodes]
        tmp = self.metrics_csv.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=METRIC_FIELDS)
            writer.writeheader()
            writer.writerows(rows)
        os.replace(tmp, self.metrics_csv)

    def write_summary(self, summary: Mapping) -> None:
        atomic_write(self.summary_json, json.dumps(summary, indent=2, sort_keys=True) + "\n")

    def read_summary(self) -> dict:
        return json.loads(self.summary_json.read_text())


def atomic_write(path: Path, text: str) -> None:
    """Write `text` to `path` through a sibling temporary file and a rename: a reader sees the old file or the
    new one, never half of it."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
