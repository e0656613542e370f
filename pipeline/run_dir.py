"""A run directory: resolved config, metrics.csv (one row per decision-map episode), summary.json, checkpoints, plots.

Reports read run directories, never live objects, so any run (local or distributed) can be tabulated again.
"""

from __future__ import annotations

import csv
import datetime as dt
import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path

METRIC_FIELDS = ("episode", "frames", "updates", "steps", "reward", "success", "streak", "loss", "q_mean",
                 "epsilon", "wall_time")
"""Columns of metrics.csv. Everything but `wall_time` is a function of the seed (see the determinism test)."""


class RunDirectory:
    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)

    @classmethod
    def create(cls, root: str | os.PathLike, algo: str, seed: int, explicit: str | None = None) -> RunDirectory:
        if explicit:
            path = Path(explicit)
        else:
            stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
            path = Path(root) / f"{stamp}-{algo}-{seed}"
            suffix = 1
            while path.exists():  # two runs in the same second
                path = Path(root) / f"{stamp}-{algo}-{seed}-{suffix}"
                suffix += 1
        path.mkdir(parents=True, exist_ok=True)
        return cls(path)

    @classmethod
    def existing(cls, path: str | os.PathLike, key: str = "resume") -> RunDirectory:
        """An earlier run directory; `key` is the config key that named it, for the error."""
        run = cls(path)
        if not (run.path / "config.yaml").is_file():
            raise ValueError(f"{key}={str(path)!r} is not a canopy run directory (no config.yaml in it)")
        return run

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
        _atomic_write(self.path / "config.yaml", text)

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
        _atomic_write(self.summary_json, json.dumps(summary, indent=2, sort_keys=True) + "\n")

    def read_summary(self) -> dict:
        return json.loads(self.summary_json.read_text())


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
