"""Logging through `torchrl.record.loggers`: wandb (offline by default), CSV, tensorboard, or none.

wandb never blocks on a login here: `mode: offline` writes the run under `<run dir>/wandb`, to be uploaded later
with `wandb sync <run dir>/wandb/offline-run-*`; `logger.mode=online` logs live where the network allows it.
Images and videos go through the backend's own experiment object where TorchRL's loggers have no call for them.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

LOGGER_BACKENDS = ("wandb", "csv", "tensorboard", "none")


class RunLogger:
    """A TorchRL logger (or none) with the few calls the training loop needs."""

    def __init__(self, backend: str, run_dir: Path, exp_name: str, config: Mapping | None = None,
                 project: str = "canopy", mode: str = "offline") -> None:
        if backend not in LOGGER_BACKENDS:
            raise ValueError(f"logger.backend must be one of {', '.join(LOGGER_BACKENDS)}; got {backend!r}")
        self.backend = backend
        self.run_dir = Path(run_dir)
        self.logger = None
        if backend == "wandb":
            if mode not in ("offline", "online"):
                raise ValueError(f"logger.mode must be one of offline, online; got {mode!r}")
            os.environ.setdefault("WANDB_SILENT", "true")
            if mode == "offline":
                os.environ["WANDB_MODE"] = "offline"
            from torchrl.record.loggers import WandbLogger

            self.logger = WandbLogger(exp_name, offline=mode == "offline", save_dir=str(self.run_dir),
                                      project=project, config=dict(config or {}), log_env_packages=False)
        elif backend == "csv":
            from torchrl.record.loggers import CSVLogger

            self.logger = CSVLogger(exp_name, log_dir=str(self.run_dir / "csv_logs"))
        elif backend == "tensorboard":
            try:
                import tensorboard  # noqa: F401
            except ImportError as err:
                raise ValueError("logger=tensorboard needs the tensorboard package: pip install tensorboard") from err
            from torchrl.record.loggers import TensorboardLogger

            self.logger = TensorboardLogger(exp_name, log_dir=str(self.run_dir / "tb_logs"))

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


def _to_uint8(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.dtype == np.uint8:
        return image
    return np.clip((image + 1.0) * 127.5, 0, 255).astype(np.uint8)
