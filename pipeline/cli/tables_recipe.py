"""What recipes/paper_tables.py does: check the protocol, hand its jobs to a launcher, build the tables."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from omegaconf import DictConfig

from modules import check_algo
from pipeline.cli.schemas import TablesSettings
from pipeline.evaluation.archive import PROTOCOL_FILE, archive, restore
from pipeline.evaluation.jobs import MissionRules, ProtocolJob, job_status
from pipeline.evaluation.launchers import LauncherConfig, launch
from pipeline.evaluation.mission import mission_spec
from pipeline.evaluation.reports import build_tables
from pipeline.training.config_schema import typed


@dataclass(frozen=True)
class Protocol:
    """The checked config: where everything goes, what every job shares, which jobs and where they run."""

    root: Path
    preset: str
    algos: tuple[str, ...]
    seeds: tuple[int, ...]
    tests: tuple[str, ...]
    train_overrides: tuple[str, ...]
    rules: MissionRules
    launcher: LauncherConfig
    tables_only: bool
    weather_draws: int = 0  # paired F400 flights per weather (jobs.py's weather pairs)
    weather_mode: str = "computer_vision"
    archive: Path | None = None  # where the results are kept without the weights (evaluation/archive.py)

    def jobs(self) -> list[ProtocolJob]:
        return [ProtocolJob(str(self.root), algo, seed, self.train_overrides, self.tests, self.rules,
                            self.weather_draws, self.weather_mode)
                for seed in self.seeds for algo in self.algos]

    def identity(self) -> dict:
        """What a root's runs must share to be tabulated together (algorithms, seeds and weather draws may
        grow)."""
        return {"preset": self.preset, "train_overrides": list(self.train_overrides), "tests": list(self.tests),
                "rules": asdict(self.rules)}



def tables_settings(cfg: DictConfig) -> TablesSettings:
    """recipes/config/paper_tables.yaml, composed, as its typed record (each bad value one line naming the key)."""
    return typed(TablesSettings, cfg)


def plan_protocol(config: TablesSettings) -> Protocol:
    """`config` checked (each bad value a ValueError of one line, before anything is written)."""
    preset = config.preset
    algos = tuple(check_algo(a) for a in config.algos)
    tests = tuple(mission_spec(t).name for t in config.tests)
    seeds = tuple(config.seeds if config.seeds is not None else preset.seeds)
    if not algos or not seeds or not tests:
        raise ValueError("algos, seeds and tests must each name at least one")
    rules, launcher, draws, pair_mode = preset.mission, config.launcher, preset.weather_draws, preset.weather_mode
    root = Path(config.root) if config.root else Path("runs") / f"paper_tables-{preset.name}"
    kept = Path(config.archive).resolve() if config.archive else None
    protocol = Protocol(root.resolve(), preset.name, algos, seeds, tests, tuple(preset.train_overrides), rules,
                        launcher, config.tables_only, draws, pair_mode, kept)
    places = [("root", config.root or str(root), protocol.root)] if not protocol.tables_only else []
    if kept is not None:
        places.append(("archive", config.archive, kept))
    for key, given, where in places:
        saved = where / PROTOCOL_FILE
        theirs = json.loads(saved.read_text()) if saved.is_file() else protocol.identity()
        if isinstance(theirs.get("rules"), dict):  # written before a rule existed: it read as that rule's default
            theirs["rules"] = asdict(MissionRules(**theirs["rules"]))
        if theirs != protocol.identity():
            diff = sorted(k for k in theirs.keys() | protocol.identity().keys()
                          if theirs.get(k) != protocol.identity().get(k))
            raise ValueError(f"{key}={given!r} holds another protocol's runs (its {', '.join(diff)} differ: see "
                             f"{saved}); choose another {key} (nothing was written)")
    return protocol


def run_protocol(protocol: Protocol) -> dict[str, dict]:
    """Write protocol.json, then run every job that is not done on the chosen launcher; statuses by job."""
    protocol.root.mkdir(parents=True, exist_ok=True)
    (protocol.root / PROTOCOL_FILE).write_text(json.dumps(protocol.identity(), indent=2) + "\n")
    jobs = protocol.jobs()
    if protocol.archive is not None:
        restored = restore(protocol.archive, protocol.root, jobs)
        if restored:
            print(f"restored from {protocol.archive} (finished there): {', '.join(restored)}", flush=True)
    todo = [job for job in jobs if job_status(job)["state"] != "done"]
    print(f"protocol {protocol.preset} in {protocol.root}: {len(jobs)} jobs, {len(jobs) - len(todo)} done, "
          f"{len(todo)} to run on launcher {protocol.launcher.name}", flush=True)
    launch(todo, protocol.launcher)
    return {job.name: job_status(job) for job in jobs}


def print_status(statuses: dict[str, dict]) -> None:
    for name, status in statuses.items():
        extra = f" ({status['why']}; log {status['log']})" if status["state"] == "failed" else ""
        print(f"  {name}: {status['state']}, {status.get('tests', 0)} tests flown{extra}", flush=True)


def q_value_decay_figure(root: Path, seed: int = 0, rounds: int = 40) -> Path | None:
    """recipes/q_value_decay.py from the trained DDQN* and EDDQN of `seed`, once both have trained, into
    <root>/tables/q_value_decay/ (the paper's box plots, from trained models); None while one is missing."""
    out = root / "tables" / f"q_value_decay-{seed}"
    if (out / "summary.json").is_file():
        return out
    if not all((root / f"{algo}-{seed}" / name).exists() for algo in ("ddqn", "eddqn")
               for name in ("summary.json", "checkpoint")):  # an archive or a restored job has no weights
        return None
    shutil.rmtree(out, ignore_errors=True)  # an earlier attempt that did not finish
    recipe = Path(__file__).resolve().parents[2] / "recipes" / "q_value_decay.py"
    proc = subprocess.run([sys.executable, str(recipe), f"runs={root}", f"seed={seed}", f"run.dir={out}",
                           f"rounds={rounds}", "logger=none"], capture_output=True, text=True)
    if proc.returncode != 0:
        print(f"q-value decay from the trained models failed: {proc.stderr.strip().splitlines()[-1:]}", flush=True)
        return None
    return out


def print_tables(root: Path, started: float, kept: Path | None = None, planned: Sequence[str] = ()) -> None:
    """Build every table the finished runs under `root` allow (pipeline/evaluation/reports.py) and print them;
    with `kept`, archive the root's results there first and build the tables from the archive."""
    if (root / PROTOCOL_FILE).is_file():
        decay = q_value_decay_figure(root)
        if decay is not None:
            print(f"q-value decay of the trained DDQN* and EDDQN: {decay}")
        if kept is not None:
            print(f"archived into {kept}: {', '.join(archive(root, kept)) or 'no jobs'}", flush=True)
    where = kept if kept is not None else root
    written = build_tables(where, planned)
    print(f"tables in {where / 'tables'} ({len(written)} files) after {time.perf_counter() - started:.0f} s:")
    for path in written:
        print(path.read_text())
