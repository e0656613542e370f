"""A protocol root's results without its weights: small enough to commit, so that a machine that loses the root
loses no finished result. The tables are built from an archive as from a root, and a new root restored from
one skips the jobs that had finished.

    <archive>/protocol.json, <archive>/tables/         as in the root (tables rebuilt there)
    <archive>/<algo>-<seed>/summary.json, config.yaml  training's result and config, metrics.csv when logged
    <archive>/<algo>-<seed>/sequence/NN-<test>/        mission.json, mission_row.{md,csv} of each finished test
    <archive>/<algo>-<seed>/weather_pairs/D-<test>/    the same for each finished paired flight
    <archive>/jobs/<algo>-<seed>/                      job.json, status.json, job.log

About 0.5 MB a job (a mission.json is kept compact: the same values without the indentation). What stays
behind: checkpoints, the models each test leaves (5–20 MB each), replay, the PNGs of single flights. So an
archived job that had not finished cannot continue from the archive: restored into a new root, it starts over
(its archived tests are replaced when it is archived again).
"""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

from pipeline.evaluation.jobs import ProtocolJob, job_status
from pipeline.training.run_dir import LOCK_NAME

PROTOCOL_FILE = "protocol.json"
RUN_FILES = ("summary.json", "config.yaml", "metrics.csv")
FLIGHT_FILES = ("mission.json", "mission_row.md", "mission_row.csv")
JOB_FILES = ("job.json", "status.json", "job.log")
FLIGHT_DIRS = ("sequence", "weather_pairs")


def _check_same_protocol(source: Path, dest: Path) -> None:
    mine, theirs = source / PROTOCOL_FILE, dest / PROTOCOL_FILE
    if mine.is_file() and theirs.is_file() and json.loads(mine.read_text()) != json.loads(theirs.read_text()):
        raise ValueError(f"archive {str(dest)!r} holds another protocol's results (its {theirs} differs from "
                         f"{mine}); choose another archive (nothing was written)")


def _copy(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    if src.name == "mission.json":  # indented routes are 4 lines a cell: compact, the same values, ~4x smaller
        dst.write_text(json.dumps(json.loads(src.read_text()), separators=(",", ":")) + "\n")
    else:
        shutil.copy2(src, dst)


def _copy_job(job_name: str, source: Path, dest: Path, *, root_in_spec: Path) -> None:
    """One job's result files from `source` to `dest` (a fresh directory)."""
    run = source / job_name
    for name in RUN_FILES:
        if (run / name).is_file():
            _copy(run / name, dest / job_name / name)
    for flights in FLIGHT_DIRS:
        for flight in sorted((run / flights).glob("*/mission.json")):
            for name in FLIGHT_FILES:
                if (flight.parent / name).is_file():
                    _copy(flight.parent / name, dest / job_name / flights / flight.parent.name / name)
    for name in JOB_FILES:
        path = source / "jobs" / job_name / name
        if path.is_file():
            _copy(path, dest / "jobs" / job_name / name)
    spec = dest / "jobs" / job_name / "job.json"
    if spec.is_file():  # the job's root is where it now lies
        spec.write_text(replace(ProtocolJob.from_json(spec.read_text()), root=str(root_in_spec)).to_json())


def _replace_job(job_name: str, source: Path, dest: Path, *, root_in_spec: Path) -> None:
    """Copy into a scratch directory, then swap it in: a job's archived files are all from one attempt."""
    scratch = dest / f".incoming-{job_name}"
    shutil.rmtree(scratch, ignore_errors=True)
    _copy_job(job_name, source, scratch, root_in_spec=root_in_spec)
    for part in (Path(job_name), Path("jobs") / job_name):
        shutil.rmtree(dest / part, ignore_errors=True)
        if (scratch / part).exists():
            (dest / part).parent.mkdir(parents=True, exist_ok=True)
            (scratch / part).rename(dest / part)
    shutil.rmtree(scratch)


def job_names(root: Path) -> list[str]:
    return sorted(p.parent.name for p in Path(root).glob("jobs/*/job.json"))


def archive(root: Path, dest: Path) -> list[str]:
    """Copy every job's results from protocol root `root` into `dest`; the jobs archived. A job archived
    before is replaced whole; jobs only the archive holds are kept. ValueError if `dest` holds another
    protocol's results."""
    root, dest = Path(root).resolve(), Path(dest).resolve()
    _check_same_protocol(root, dest)
    dest.mkdir(parents=True, exist_ok=True)
    _copy(root / PROTOCOL_FILE, dest / PROTOCOL_FILE)
    names = job_names(root)
    for name in names:
        _replace_job(name, root, dest, root_in_spec=dest)
    for figure in sorted((root / "tables").glob("q_value_decay-*")):  # built from the models, which stay behind
        shutil.rmtree(dest / "tables" / figure.name, ignore_errors=True)
        shutil.copytree(figure, dest / "tables" / figure.name, ignore=shutil.ignore_patterns(LOCK_NAME))
    return names


def restore(dest: Path, root: Path, jobs: list[ProtocolJob]) -> list[str]:
    """Copy into `root` the archived results of those `jobs` that had finished and that `root` does not hold;
    the jobs restored. A job that had not finished is left to run from the start."""
    dest, root = Path(dest).resolve(), Path(root).resolve()
    if not (dest / PROTOCOL_FILE).is_file():
        return []
    _check_same_protocol(root, dest)
    restored = []
    for job in jobs:
        archived = replace(job, root=str(dest))
        if job_status(archived)["state"] != "done" or Path(job.run_dir).exists():
            continue
        _replace_job(job.name, dest, root, root_in_spec=root)
        restored.append(job.name)
    if restored and not (root / PROTOCOL_FILE).is_file():
        _copy(dest / PROTOCOL_FILE, root / PROTOCOL_FILE)
    return restored
