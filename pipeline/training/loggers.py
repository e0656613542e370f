"""Logging through `torchrl.record.loggers`: wandb (offline by default), CSV, tensorboard, or none.

wandb never blocks on a login here: `mode: offline` writes the run under `<run dir>/wandb`, to be uploaded later
with `wandb sync <run dir>/wandb/offline-run-*`; `logger.mode=online` logs live where the network allows it.
Images and videos go through the backend's own experiment object where TorchRL's loggers have no call for them.

A resumed run continues its logger where its checkpoint was written (`resume_step`, the frames then): the same
wandb run (`run_id`, kept in the checkpoint), the CSV logger's files cut back to that step before it appends
again, tensorboard's events after it purged. What the killed run logged past its checkpoint is logged again,
with the same values (a resume is exact, training/env_replay.py); wandb, which cannot forget, shows those points
twice.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from pipeline.training.loop_state import LoopState

LOGGER_BACKENDS = ("wandb", "csv", "tensorboard", "none")
LOGGER_MODES = ("offline", "online")
LOGGER_OPTIONS = ("backend", "project", "mode")


def check_logger(node: Mapping) -> None:
    """The `logger:` node's keys and values (before a run directory is made)."""
    unknown = sorted(set(node) - set(LOGGER_OPTIONS))
    if unknown:
        raise ValueError(f"unknown logger option(s) {', '.join(unknown)}; allowed: {', '.join(LOGGER_OPTIONS)}")
    backend = node.get("backend", "none")
    if backend not in LOGGER_BACKENDS:
        raise ValueError(f"logger.backend must be one of {', '.join(LOGGER_BACKENDS)}; got {backend!r}")
    if node.get("mode", "offline") not in LOGGER_MODES:
        raise ValueError(f"logger.mode must be one of {', '.join(LOGGER_MODES)}; got {node.get('mode')!r}")
    if not isinstance(node.get("project", "canopy"), str):
        raise ValueError(f"logger.project must be a string; got {node.get('project')!r}")
    if backend == "tensorboard":
        try:
            import tensorboard  # noqa: F401
        except ImportError as err:
            raise ValueError("logger=tensorboard needs the tensorboard package: pip install tensorboard") from err


class RunLogger:
    """A TorchRL logger (or none) with the few calls the training loop needs."""

    def __init__(self, backend: str, run_dir: Path, exp_name: str, config: Mapping | None = None,
                 project: str = "canopy", mode: str = "offline", run_id: str | None = None,
                 resume_step: int | None = None) -> None:
        check_logger({"backend": backend, "project": project, "mode": mode})
        self.backend = backend
        self.run_dir = Path(run_dir)
        self.logger = None
        if backend == "wandb":
            os.environ.setdefault("WANDB_SILENT", "true")
            if mode == "offline":
                os.environ["WANDB_MODE"] = "offline"
            from torchrl.record.loggers import WandbLogger

            # TorchRL opens it with resume="allow": the same id continues the same wandb run.
            self.logger = WandbLogger(exp_name, offline=mode == "offline", save_dir=str(self.run_dir), id=run_id,
                                      project=project, config=dict(config or {}), log_env_packages=False)
        elif backend == "csv":
            from torchrl.record.loggers import CSVLogger

            if resume_step is not None:
                _cut_csv_logs(self.run_dir / "csv_logs" / exp_name / "scalars", resume_step)
            self.logger = CSVLogger(exp_name, log_dir=str(self.run_dir / "csv_logs"))
        elif backend == "tensorboard":
            self.logger = _tensorboard_logger(exp_name, str(self.run_dir / "tb_logs"),
                                              None if resume_step is None else resume_step + 1)

    def log_scalars(self, values: Mapping[str, float], step: int) -> None:
        if self.logger is None:
            return
        for name, value in values.items():
            if value is not None and np.isfinite(value):
                self.logger.log_scalar(name, float(value), step=step)

    def log_image(self, name: str, image: np.ndarray, step: int) -> None:
        """An RGB (H, W, 3) uint8 or grey (H, W) float in [-1, 1] image."""
        if self.logger is None:
            return
        image = _to_uint8(image)
        if self.backend == "wandb":
            import wandb

            self.logger.experiment.log({name: wandb.Image(image)}, step=step)
        elif self.backend == "tensorboard":
            self.logger.experiment.add_image(name, image, step, dataformats="HWC" if image.ndim == 3 else "HW")
        # CSVLogger has no images; the run directory's plots and GIF hold them.

    def log_video_file(self, name: str, path: Path, step: int) -> None:
        if self.backend == "wandb":
            import wandb

            self.logger.experiment.log({name: wandb.Video(str(path), format="gif")}, step=step)

    def finish(self) -> None:
        if self.backend == "wandb":
            self.logger.experiment.finish()


def log_batch(logger: RunLogger, batch, rows: list[dict], state: LoopState, *, eps: float, lr: float,
               log_images_every: int) -> None:
    step, tracker = state.frames, state.tracker
    scalars = {"train/loss": state.loss, "train/q_mean": state.q_mean,
               "train/epsilon": eps, "train/streak": tracker.streak,
               "train/episodes": tracker.episodes, "train/updates": state.updates,
               "train/lr": lr}
    probe = state.image_effect
    if probe:
        scalars.update({"train/image_zero_share": probe["zero_share"], "train/image_dead_units": probe["dead_units"],
                        "train/image_dq_over_spread": probe["dq_over_spread"],
                        "train/image_action_changed": probe["action_changed"]})
    if rows:
        scalars.update({"train/episode_reward": sum(r["reward"] for r in rows) / len(rows),
                        "train/episode_steps": sum(r["steps"] for r in rows) / len(rows),
                        "train/success_rate": sum(r["success"] for r in rows) / len(rows)})
    logger.log_scalars(scalars, step)
    if (state.batches - 1) % log_images_every == 0:  # the first batch, then every N
        last = batch.reshape(-1)[-1]
        logger.log_image("train/decision_map", last["decision_map"].repeat_interleave(8, 0)
                         .repeat_interleave(8, 1).numpy(), step)
        logger.log_image("train/camera", last["image"][0].numpy(), step)


def _cut_csv_logs(scalars: Path, step: int) -> None:
    """Keep the rows of TorchRL's CSV logger files (`step,value`) up to `step`: a resume logs the rest again."""
    for path in sorted(scalars.rglob("*.csv")) if scalars.is_dir() else ():
        with open(path, newline="") as f:
            rows = [r for r in csv.reader(f) if r and _step_of(r) <= step]
        tmp = path.with_name(f".{path.name}.tmp")
        with open(tmp, "w", newline="") as f:
            f.writelines(",".join(r) + "\n" for r in rows)
        os.replace(tmp, path)


def _step_of(row: list[str]) -> float:
    try:
        return float(row[0])
    except ValueError:
        return float("inf")


def _tensorboard_logger(exp_name: str, log_dir: str, purge_step: int | None):
    """TorchRL's TensorboardLogger whose SummaryWriter purges the events from `purge_step` on (a resume)."""
    from torch.utils.tensorboard import SummaryWriter
    from torchrl.record.loggers import TensorboardLogger

    class ResumedTensorboardLogger(TensorboardLogger):
        def _create_experiment(self) -> SummaryWriter:
            return SummaryWriter(log_dir=os.path.join(self.log_dir, self.exp_name), purge_step=purge_step)

    return ResumedTensorboardLogger(exp_name, log_dir=log_dir)


def _to_uint8(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.dtype == np.uint8:
        return image
    return np.clip((image + 1.0) * 127.5, 0, 255).astype(np.uint8)
