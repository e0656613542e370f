"""The training pipeline: env factories, collectors, replay, the training loop, checkpoints, missions, reports."""

from pipeline.env_factory import EnvFactory
from pipeline.run_dir import RunDirectory

__all__ = ["EnvFactory", "RunDirectory"]
