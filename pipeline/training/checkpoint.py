"""Checkpoints that cannot lie: written by TorchRL's `torchrl.checkpoint.Checkpoint`, sealed with a checksum
manifest, verified before anything is loaded, and read without ever writing a byte.

Writing (`TrainCheckpoint.save`), in a run directory `run/`:

1. the live weights and optimiser state are checked finite (a diverged run must not overwrite its last good
   checkpoint: `TrainingDiverged`);
2. TorchRL writes every component into `run/.checkpoint.next/` (one `torch.save` payload per state-dict
   component, `value.json` per JSON one, and its `manifest.json`), through its own staging directory;
3. `checksums.json` (size and SHA-256 of every file) is written last, atomically, and every file is fsync'ed;
4. the new checkpoint is read back as a loader would read it (sizes, hashes, payloads decoded, weights finite);
5. only then is it published: `checkpoint/` is moved aside to `.checkpoint.previous/`, the new one renamed into
   place, and the old one removed. A kill between the two renames leaves both complete copies; `locate` and
   `repair` find the newest.

Reading (`TrainCheckpoint.load`) opens files read-only through a directory descriptor (a checkpoint published
meanwhile by a live run is retried, not mistaken for damage), checks every file's size and SHA-256 against
`checksums.json` before any state is touched, decodes payloads with `torch.load(weights_only=True)` from the
verified bytes (no memory map: TensorDict's memory-mapped loader grows a short file on disk to the size it
expects), refuses non-finite weights, and only then restores the components. Any problem is one
`CheckpointError` line naming the checkpoint, the file and what is wrong.

The replay memory is stored as plain tensors (`ReplayState`) rather than through the buffer's own `dumps`,
whose `loads` unpickles a file (a checkpoint from elsewhere must not be able to run code here), or its
`state_dict`, which in torchrl 0.15 is tensors too but holds every slot of the storage, filled or not.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator, Mapping, MutableMapping
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDict
from torchrl.checkpoint import Checkpoint, StateDictCheckpointAdapter
from torchrl.checkpoint import CheckpointError as TorchRLCheckpointError
from torchrl.data import TensorDictReplayBuffer

from pipeline.run_errors import TrainingDiverged  # noqa: F401  (raised here; re-exported)
from pipeline.training.prioritized_replay import FlatPrioritizedSampler

FORMAT = "canopy-train-2"
LEGACY_FORMATS = ("canopy-train-1",)  # TensorDict memory-mapped payloads, no checksums: missions only
CHECKSUMS = "checksums.json"
CHECKSUMS_FORMAT = "canopy-checksums-1"
MANIFEST = "manifest.json"
FINITE_COMPONENTS = ("loss", "optimizer")  # weights and optimiser moments: never NaN or inf in a sound run
APPLY_LAST = ("collector", "rng")  # the collector replays its env, then the global RNGs are put back
_CHUNK = 1 << 20


class CheckpointError(ValueError):
    """A checkpoint that is missing, damaged, foreign or unsound; the message is one line naming the file."""


class ReplayState:
    """The replay memory's content and write cursor as a state dict of tensors: the transitions stored so far,
    where `TensorDictReplayBuffer.state_dict` (torchrl 0.15) saves the whole `LazyTensorStorage`, every slot of
    `learner.buffer_size` from the first checkpoint on (tests/test_checkpoint.py,
    test_a_checkpoint_holds_the_replay_stored_so_far_not_its_capacity)."""

    def __init__(self, buffer: TensorDictReplayBuffer) -> None:
        self.buffer = buffer

    def state_dict(self) -> dict[str, Any]:
        size = len(self.buffer)
        if size == 0:
            return {"size": 0, "cursor": 0, "data": {}, **self._priorities()}
        data = self.buffer.storage[:size].flatten_keys("/")
        return {"size": size, "cursor": int(self.buffer._writer._cursor),
                "data": {k: v.clone() for k, v in data.items()}, **self._priorities()}

    def _priorities(self) -> dict[str, Any]:
        """A prioritised replay's priorities and sampler RNG (`FlatPrioritizedSampler.state_dict`)."""
        sampler = self.buffer.sampler
        return {"priorities": sampler.state_dict()} if isinstance(sampler, FlatPrioritizedSampler) else {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.buffer.empty()
        sampler = self.buffer.sampler
        if isinstance(sampler, FlatPrioritizedSampler):
            if "priorities" not in state:
                raise CheckpointError("the checkpoint's replay has no priorities (it was saved with "
                                      "learner.prioritized=false); resume it with learner.prioritized=false")
            sampler.load_state_dict(state["priorities"])
        if int(state["size"]) == 0:
            return
        data = TensorDict(dict(state["data"]), batch_size=[int(state["size"])]).unflatten_keys("/")
        # Into the storage as saved, past the buffer's transforms: their inverses made these transitions once
        # (an n-step sum must not be taken again; the bf16 cast is idempotent either way).
        self.buffer.storage.set(torch.arange(len(data)), data)
        self.buffer._writer._cursor = int(state["cursor"])


class _Moved(Exception):
    """The directory being read was replaced by a newer checkpoint while it was read."""


class TrainCheckpoint:
    """Everything a resumed run needs: networks (online and target), optimizer, replay, counters, RNG states,
    and (single-process collectors) the collector's env and carrier."""

    def __init__(self, path: Path, algo: str, **components: Any) -> None:
        self.path = Path(path)
        self.algo = algo
        self.components = dict(components)
        self.checkpoint = Checkpoint(format="directory", strict="error")
        for name, component in components.items():
            stateful = callable(getattr(component, "state_dict", None))
            self.checkpoint.register(name, component,
                                     adapter=StateDictCheckpointAdapter(payload_format="torch") if stateful else None)

    # --- where ------------------------------------------------------------------------------------------------
    @property
    def _next(self) -> Path:
        return self.path.with_name(f".{self.path.name}.next")

    @property
    def _previous(self) -> Path:
        return self.path.with_name(f".{self.path.name}.previous")

    def exists(self) -> bool:
        try:
            self.locate()
        except CheckpointError:
            return False
        return True

    def locate(self) -> Path:
        """The directory holding the newest complete checkpoint, without changing anything on disk."""
        if (self.path / CHECKSUMS).is_file() or (self.path / MANIFEST).is_file():
            return self.path
        for leftover in (self._next, self._previous):  # a kill between the two renames of a publish
            if (leftover / CHECKSUMS).is_file():
                return leftover
        raise CheckpointError(f"no checkpoint in {self.path} (no {CHECKSUMS} or {MANIFEST} there)")

    def repair(self) -> None:
        """Put a checkpoint left aside by a kill mid-publish back in place and drop half-written ones.

        Only for the process that owns the run directory (a resume), never for a reader."""
        if not self.path.exists():
            for leftover in (self._next, self._previous):
                if (leftover / CHECKSUMS).is_file():
                    os.replace(leftover, self.path)
                    _fsync_dir(self.path.parent)
                    break
        if self.path.exists():
            for leftover in (self._next, self._previous):
                _remove(leftover)

    # --- writing ----------------------------------------------------------------------------------------------
    def save(self) -> Path:
        """Write, seal, verify, then publish; the previous checkpoint stays in place until the new one is sound."""
        for name in FINITE_COMPONENTS:
            if name in self.components:
                bad = _first_non_finite(self.components[name].state_dict())
                if bad is not None:
                    raise TrainingDiverged(f"training diverged: {name} {bad} is no longer finite; the last good "
                                           f"checkpoint in {self.path} was kept")
        staging = self._next
        _remove(staging)
        self.checkpoint.save(staging, metadata={"format": FORMAT, "algo": self.algo})
        files = {}
        for file in sorted(p for p in staging.rglob("*") if p.is_file()):
            digest, size = _hash_file(file, fsync=True)
            files[file.relative_to(staging).as_posix()] = {"size": size, "sha256": digest}
        _atomic_write(staging / CHECKSUMS, json.dumps({"format": CHECKSUMS_FORMAT, "files": files}, indent=1,
                                                      sort_keys=True) + "\n")
        _fsync_dir(staging)
        # Read it back as `load` would (the replay memory only by its checksum: it is the large one).
        self._decode(staging, [n for n in self.components if n != "replay"], check_meta=True)
        if self.path.exists():
            _remove(self._previous)
            os.replace(self.path, self._previous)
        os.replace(staging, self.path)
        _fsync_dir(self.path.parent)
        _remove(self._previous)
        return self.path

    # --- reading ----------------------------------------------------------------------------------------------
    def load(self, components: Iterable[str] | None = None, *, allow_legacy: bool = False) -> None:
        """Restore in place (all components, or the named ones) once every file has been verified; any problem
        is one CheckpointError naming the checkpoint and the file, and then nothing has been changed.

        `allow_legacy` reads a checkpoint of an earlier canopy (no checksums) from a temporary copy: for
        missions and traces, never for a resume, which needs the state only the current format holds."""
        names = list(self.components) if components is None else list(components)
        for attempt in range(3):
            directory = self.locate()
            if not (directory / CHECKSUMS).is_file():
                self._load_legacy(directory, names, allow_legacy)
                return
            try:
                states = self._decode(directory, names, check_meta=True)
                break
            except _Moved:
                if attempt == 2:
                    raise CheckpointError(f"checkpoint {self.path} kept changing while it was read (a live run "
                                          "checkpointing quickly); try again") from None
        for name in sorted(names, key=lambda n: (n in APPLY_LAST, APPLY_LAST.index(n) if n in APPLY_LAST else 0)):
            _apply(self.components[name], states[name])

    def _decode(self, directory: Path, names: list[str], check_meta: bool) -> dict[str, Any]:
        """Verify every file of `directory` against checksums.json, then decode the named components."""
        with _DirectoryReader(directory) as reader:
            try:
                sealed = json.loads(reader.read(CHECKSUMS))
                files = sealed["files"]
                if sealed.get("format") != CHECKSUMS_FORMAT or not isinstance(files, Mapping):
                    raise ValueError(f"format {sealed.get('format')!r}")
            except (ValueError, KeyError, TypeError, AttributeError) as err:
                raise reader.damaged(f"{CHECKSUMS} is unreadable ({_reason(err)})") from None
            for rel, record in files.items():
                reader.verify(rel, record)
            manifest = json.loads(reader.read(MANIFEST, files))
            if check_meta:
                self._check_metadata(directory, manifest.get("metadata", {}))
            records = manifest.get("components", {})
            missing = [n for n in names if n not in records]
            if missing:
                raise CheckpointError(f"checkpoint {directory} has no {', '.join(missing)} (it holds "
                                      f"{', '.join(sorted(records))}); it was not written by this kind of run")
            states: dict[str, Any] = {}
            for name in names:
                record = records[name]
                if record.get("adapter") == "torchrl.state_dict":
                    rel = f"{record['path']}/{StateDictCheckpointAdapter.state_torch}"
                    try:
                        states[name] = torch.load(io.BytesIO(reader.read(rel, files)), weights_only=True,
                                                  map_location="cpu")
                    except (RuntimeError, ValueError, EOFError, OSError, TypeError) as err:
                        raise reader.damaged(f"{rel} cannot be decoded ({_reason(err)})") from None
                elif record.get("adapter") == "torchrl.json":
                    rel = f"{record['path']}/value.json"
                    states[name] = json.loads(reader.read(rel, files))
                else:
                    raise CheckpointError(f"checkpoint {directory}: component {name} has adapter "
                                          f"{record.get('adapter')!r}, which canopy does not read")
                if name in FINITE_COMPONENTS:
                    bad = _first_non_finite(states[name])
                    if bad is not None:
                        raise CheckpointError(f"checkpoint {directory} holds non-finite values in {rel} ({name} "
                                              f"{bad}); refusing it (nothing was loaded, nothing was changed)")
            return states

    def _check_metadata(self, directory: Path, meta: Mapping) -> None:
        if not isinstance(meta, Mapping) or meta.get("format") not in (FORMAT, *LEGACY_FORMATS):
            got = meta.get("format") if isinstance(meta, Mapping) else None
            raise CheckpointError(f"checkpoint {directory} is not a canopy training checkpoint "
                                  f"(format {got!r}, expected {FORMAT!r})")
        if meta.get("algo") != self.algo:
            raise CheckpointError(f"checkpoint {directory} was written by algo={meta.get('algo')}; this run is "
                                  f"algo={self.algo}")

    def _load_legacy(self, directory: Path, names: list[str], allow_legacy: bool) -> None:
        try:
            meta = json.loads((directory / MANIFEST).read_text()).get("metadata", {})
        except (json.JSONDecodeError, AttributeError, OSError) as err:
            raise CheckpointError(f"checkpoint {directory} has an unreadable {MANIFEST}: {_reason(err)}") from None
        self._check_metadata(directory, meta)
        if not allow_legacy:
            raise CheckpointError(f"checkpoint {directory} was written by an earlier canopy ({meta.get('format')}, "
                                  "without checksums); it can still fly missions, but a resume needs a "
                                  f"{FORMAT} checkpoint: start a new run")
        # TensorDict's loader memory-maps its payload files and can grow a short one: it reads a copy.
        with tempfile.TemporaryDirectory(prefix="canopy-legacy-") as tmp:
            copy = Path(tmp) / "checkpoint"
            shutil.copytree(directory, copy)
            try:
                self.checkpoint.load(copy, components=names, tensor_load_kwargs={"weights_only": True})
            except (TorchRLCheckpointError, RuntimeError, KeyError, ValueError, TypeError, OSError) as err:
                raise CheckpointError(f"checkpoint {directory} cannot be loaded: {_reason(err)}") from None
        for name in names:
            if name in FINITE_COMPONENTS:
                bad = _first_non_finite(self.components[name].state_dict())
                if bad is not None:
                    raise CheckpointError(f"checkpoint {directory} holds non-finite values ({name} {bad}); "
                                          "refusing it")


class _DirectoryReader:
    """Reads files of one checkpoint directory read-only, through a descriptor of the directory itself, so that a
    checkpoint published over it meanwhile is noticed (`_Moved`) instead of being read half old, half new."""

    def __init__(self, directory: Path) -> None:
        self.directory = directory

    def __enter__(self) -> _DirectoryReader:
        try:
            self.fd = os.open(self.directory, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        except FileNotFoundError:
            raise _Moved() from None
        return self

    def __exit__(self, *exc) -> None:
        os.close(self.fd)

    def moved(self) -> bool:
        try:
            return os.stat(self.directory).st_ino != os.fstat(self.fd).st_ino
        except FileNotFoundError:
            return True

    def damaged(self, what: str) -> Exception:
        if self.moved():
            return _Moved()
        return CheckpointError(f"checkpoint {self.directory} is damaged: {what}; refusing it (nothing was loaded, "
                               "nothing was changed)")

    def _chunks(self, rel: str) -> Iterator[bytes]:
        try:
            fd = os.open(rel, os.O_RDONLY, dir_fd=self.fd)
        except FileNotFoundError:
            raise self.damaged(f"{rel} is missing") from None
        with os.fdopen(fd, "rb") as f:
            while chunk := f.read(_CHUNK):
                yield chunk

    def verify(self, rel: str, record: Mapping) -> None:
        if not isinstance(record, Mapping) or "size" not in record or "sha256" not in record:
            raise self.damaged(f"{CHECKSUMS} has no size and sha256 for {rel}")
        digest, size = hashlib.sha256(), 0
        for chunk in self._chunks(rel):
            digest.update(chunk)
            size += len(chunk)
        if size != record["size"]:
            raise self.damaged(f"{rel} has {size} bytes where {CHECKSUMS} says {record['size']}")
        if digest.hexdigest() != record["sha256"]:
            raise self.damaged(f"{rel} does not match its SHA-256 in {CHECKSUMS}")

    def read(self, rel: str, files: Mapping | None = None) -> bytes:
        """The bytes of `rel`; with `files` (checksums.json's table) they are checked again once read."""
        if files is not None and rel not in files:
            raise self.damaged(f"{rel} is not listed in {CHECKSUMS}")
        data = b"".join(self._chunks(rel))
        if files is not None and hashlib.sha256(data).hexdigest() != files[rel]["sha256"]:
            raise self.damaged(f"{rel} changed while it was read")
        return data


def _apply(component: Any, state: Any) -> None:
    if callable(getattr(component, "load_state_dict", None)):
        component.load_state_dict(state)
    elif isinstance(component, MutableMapping) and isinstance(state, Mapping):
        component.clear()
        component.update(state)
    else:
        raise CheckpointError(f"cannot restore a {type(component).__name__} from a checkpoint")


def _first_non_finite(state: Any, prefix: str = "") -> str | None:
    """The key of the first floating-point tensor in `state` holding a NaN or an infinity, or None."""
    if isinstance(state, torch.Tensor):
        if state.is_floating_point() and not bool(torch.isfinite(state).all()):
            return prefix or "tensor"
        return None
    if isinstance(state, Mapping):
        items: Iterable = state.items()
    elif isinstance(state, (list, tuple)):
        items = enumerate(state)
    else:
        return None
    for key, value in items:
        bad = _first_non_finite(value, f"{prefix}.{key}" if prefix else str(key))
        if bad is not None:
            return bad
    return None


def _hash_file(path: Path, fsync: bool = False) -> tuple[str, int]:
    digest, size = hashlib.sha256(), 0
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            digest.update(chunk)
            size += len(chunk)
        if fsync:
            os.fsync(f.fileno())
    return digest.hexdigest(), size


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    elif path.exists() or path.is_symlink():
        path.unlink()


def _reason(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__
