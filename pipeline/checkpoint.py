"""Checkpoints on TorchRL's `torchrl.checkpoint.Checkpoint`: written to a temporary path and renamed into place, so a
kill mid-write leaves the last good checkpoint whole; read back with `torch.load(weights_only=True)` only.

The replay memory is stored as plain tensors (`ReplayState`) rather than through the buffer's own `dumps`,
whose `loads` unpickles a file: a checkpoint from elsewhere must not be able to run code here.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from tensordict import TensorDict
from torchrl.checkpoint import Checkpoint, CheckpointError
from torchrl.data import TensorDictReplayBuffer

FORMAT = "canopy-train-1"


class ReplayState:
    """The replay memory's content and write cursor as a state dict of tensors."""

    def __init__(self, buffer: TensorDictReplayBuffer) -> None:
        self.buffer = buffer

    def state_dict(self) -> dict[str, Any]:
        size = len(self.buffer)
        if size == 0:
            return {"size": 0, "cursor": 0, "data": {}}
        data = self.buffer.storage[:size].flatten_keys("/")
        return {"size": size, "cursor": int(self.buffer._writer._cursor),
                "data": {k: v.clone() for k, v in data.items()}}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.buffer.empty()
        if int(state["size"]) == 0:
            return
        data = TensorDict(dict(state["data"]), batch_size=[int(state["size"])]).unflatten_keys("/")
        self.buffer.extend(data)
        self.buffer._writer._cursor = int(state["cursor"])


class EnvRNG:
    """The episode generator of a single-process collector's env (starts and goals of decision maps)."""

    def __init__(self, env) -> None:
        self.core = env.base_env.core if hasattr(env, "base_env") else env.core

    def state_dict(self) -> dict[str, Any]:
        return {"bit_generator": self.core.rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.core.rng.bit_generator.state = state["bit_generator"]


class TrainCheckpoint:
    """Everything a resumed run needs: networks (online and target), optimizer, replay, counters, RNG states."""

    def __init__(self, path: Path, algo: str, **components: Any) -> None:
        self.path = Path(path)
        self.algo = algo
        self.checkpoint = Checkpoint(format="directory", strict="error", **components)

    def save(self) -> Path:
        return self.checkpoint.save(self.path, metadata={"format": FORMAT, "algo": self.algo})

    def load(self, components: tuple[str, ...] | None = None) -> None:
        """Restore in place (all components, or the named ones); any problem is one ValueError naming the
        checkpoint and what is wrong.

        The manifest is checked before any state is touched, so a foreign checkpoint changes nothing.
        """
        manifest_path = self.path / "manifest.json"
        if not manifest_path.is_file():
            raise ValueError(f"no checkpoint at {self.path} to resume from")
        try:
            meta = json.loads(manifest_path.read_text()).get("metadata", {})
        except (json.JSONDecodeError, AttributeError, OSError) as err:
            raise ValueError(f"checkpoint {self.path} has an unreadable manifest: {err}") from err
        if meta.get("format") != FORMAT:
            raise ValueError(f"checkpoint {self.path} is not a canopy training checkpoint "
                             f"(format {meta.get('format')!r}, expected {FORMAT!r})")
        if meta.get("algo") != self.algo:
            raise ValueError(f"checkpoint {self.path} was written by algo={meta.get('algo')}; this run is "
                             f"algo={self.algo}")
        try:
            self.checkpoint.load(self.path, components=components, tensor_load_kwargs={"weights_only": True})
        except (CheckpointError, RuntimeError, KeyError, ValueError, TypeError, OSError) as err:
            reason = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise ValueError(f"checkpoint {self.path} cannot be loaded into this run: {reason}") from err

    def exists(self) -> bool:
        return (self.path / "manifest.json").is_file()

