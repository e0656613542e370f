"""Faults a user can inflict on a run, tried on a tiny grid-only run: each check prints PASS or FAIL.

    python tests/faults.py                 # all checks, a few minutes on 2 cores
    python tests/faults.py kill_resume     # the named checks only

- truncated, scribbled, nan: a damaged checkpoint is refused by a resume and by a mission, in one line naming
  the file, and every file of the run is left as it was (same bytes, same size);
- second_writer: a second run, or a second resume, into a live run directory is refused in one line naming the
  owner's pid;
- kill_resume: a run killed (SIGKILL) after a checkpoint and resumed writes the same metrics.csv (wall_time
  aside) and the same CSV-logger files as the same run never killed;
- bad_values: bad values (range, type, unknown key, missing key) give one line naming the key, exit 2, and no
  run directory;
- capped: a run capped before any episode ends writes its summary and exits 0.

tests/test_faults.py runs the same checks under pytest.
"""

from __future__ import annotations

import csv
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Grid-only (no pybullet), 10-step decision maps, batches of 12 frames that cut episodes in the middle.
TINY = ["env.render=false", "algo.image_branch=false", "env.mission_distance=30", "env.view_distance=10",
        "env.max_steps=10", "collector.frames_per_batch=12", "train.updates_per_batch=1", "train.warmup_frames=24",
        "logger=none", "evaluation.episodes=0", "evaluation.max_decision_maps=1", "evaluation.video=false",
        "run.progress=false"]
Result = tuple[bool, str]


def _env() -> dict:
    return dict(os.environ, WANDB_MODE="offline", WANDB_SILENT="true", MPLBACKEND="Agg", OMP_NUM_THREADS="1")


def recipe(name: str, *overrides: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "recipes" / name), *overrides], capture_output=True, text=True,
                          timeout=timeout, env=_env(), cwd=ROOT)


def background(name: str, *overrides: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(ROOT / "recipes" / name), *overrides], env=_env(), cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def error_lines(proc: subprocess.CompletedProcess) -> list[str]:
    return [line for line in proc.stderr.splitlines() if line.startswith("error:")]


def one_line(proc: subprocess.CompletedProcess, *needles: str, rc: int = 2) -> Result:
    """The process exited `rc` with exactly one `error:` line, containing every needle, and no traceback."""
    lines = error_lines(proc)
    if proc.returncode != rc or len(lines) != 1 or "Traceback" in proc.stderr:
        return False, f"rc {proc.returncode}, {len(lines)} error line(s): {proc.stderr.strip()[-600:]!r}"
    missing = [n for n in needles if n not in lines[0]]
    return (not missing), lines[0] if not missing else f"{lines[0]!r} does not name {missing}"


def snapshot(directory: Path) -> dict[str, bytes]:
    return {p.relative_to(directory).as_posix(): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


def rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def without_wall_time(table: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in table]


def make_run(path: Path, *overrides: str) -> Path:
    """A finished tiny training run (checkpoint, metrics, config) at `path`."""
    proc = recipe("eddqn_forest.py", *TINY, "train.max_frames=48", *overrides, f"run.dir={path}")
    if proc.returncode != 0:
        raise RuntimeError(f"the tiny run failed: {proc.stderr[-2000:]}")
    return path


# --- damaged checkpoints ----------------------------------------------------------------------------------------
def _largest_file(checkpoint: Path) -> Path:
    return max((p for p in checkpoint.rglob("*") if p.is_file()), key=lambda p: p.stat().st_size)


def _truncate(path: Path) -> None:
    with open(path, "r+b") as f:
        f.truncate(10)


def _scribble(path: Path) -> None:
    size = path.stat().st_size
    with open(path, "r+b") as f:
        f.seek(size // 2 - 2048)
        f.write(random.Random(14).randbytes(4096))


def _nan_weight(checkpoint: Path) -> Path:
    """A NaN in the online network's first weight, with the checksums updated: a sound file of unsound weights."""
    import hashlib

    import torch

    path = next(checkpoint.glob("components/*-loss/state.pt"))
    state = torch.load(path, weights_only=True)
    key = next(k for k, v in state.items() if k.endswith("weight") and torch.is_tensor(v) and v.numel() > 1)
    state[key][(0,) * state[key].ndim] = float("nan")  # indexing, not view(-1): weights may be channels_last
    torch.save(state, path)
    table = json.loads((checkpoint / "checksums.json").read_text())
    data = path.read_bytes()
    table["files"][path.relative_to(checkpoint).as_posix()] = {"size": len(data),
                                                               "sha256": hashlib.sha256(data).hexdigest()}
    (checkpoint / "checksums.json").write_text(json.dumps(table))
    return path


def check_damaged(base: Path, work: Path, how: str) -> Result:
    """`how` (truncated, scribbled, nan) done to a copy of `base`'s checkpoint; resume and mission must refuse it
    in one line naming the file, and leave every file of the run as it was."""
    run = work / how
    shutil.copytree(base, run)
    checkpoint = run / "checkpoint"
    if how == "nan":
        target = _nan_weight(checkpoint)
    else:
        target = _largest_file(checkpoint)
        (_truncate if how == "truncated" else _scribble)(target)
    rel = target.relative_to(checkpoint).as_posix()
    before = snapshot(run)
    details = []
    for proc in (recipe("eddqn_forest.py", f"resume={run}"),
                 recipe("mission.py", f"checkpoint={run}", "mode=computer_vision", "video=false",
                        "max_decision_maps=1")):
        ok, detail = one_line(proc, rel, "non-finite" if how == "nan" else "damaged")
        if not ok:
            return False, detail
        details.append(detail)
    after = snapshot(run)
    if after != before:
        changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
        return False, f"the run changed: {changed}"
    return True, f"{details[0]} (run unchanged, {rel} still {target.stat().st_size} bytes)"


# --- a second writer --------------------------------------------------------------------------------------------
def _wait(condition: Callable[[], bool], proc: subprocess.Popen, timeout: float = 180) -> bool:
    deadline = time.time() + timeout
    while time.time() < deadline and proc.poll() is None:
        if condition():
            return True
        time.sleep(0.2)
    return False


def check_second_writer(work: Path) -> Result:
    live = work / "live"
    first = background("eddqn_forest.py", *TINY, "train.max_frames=100000", "train.checkpoint_every=1",
                       f"run.dir={live}")
    try:
        if not _wait(lambda: (live / "checkpoint" / "checksums.json").exists() and len(rows(live / "metrics.csv"))
                     >= 2, first):
            return False, "the first run did not start"
        details = []
        for proc in (recipe("eddqn_forest.py", *TINY, f"run.dir={live}"), recipe("eddqn_forest.py", f"resume={live}")):
            ok, detail = one_line(proc, f"pid {first.pid}")
            if not ok:
                return False, detail
            details.append(detail)
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait()
    episodes = [int(r["episode"]) for r in rows(live / "metrics.csv")]
    if episodes != list(range(1, len(episodes) + 1)):
        return False, "metrics.csv was written by two processes"
    return True, details[0]


# --- kill -9 and resume -----------------------------------------------------------------------------------------
def _csv_logs(run: Path) -> dict[str, str]:
    """The CSV logger's scalar files, but for wall times (the evaluation mission's `mission/wall_time_s`)."""
    scalars = run / "csv_logs" / run.name / "scalars"
    return {p.relative_to(scalars).as_posix(): p.read_text() for p in sorted(scalars.rglob("*.csv"))
            if "wall_time" not in p.name}


def check_kill_resume(work: Path, frames: int = 360, seed: int = 0) -> Result:
    """A run killed (SIGKILL) some time after a checkpoint, then resumed, against the same run never killed."""
    settings = [*TINY, "logger=csv", f"train.max_frames={frames}", f"seed={seed}"]
    whole = recipe("eddqn_forest.py", *settings, f"run.dir={work / 'whole'}")
    if whole.returncode != 0:
        return False, f"the uninterrupted run failed: {whole.stderr[-1000:]}"
    killed = work / "killed"
    proc = background("eddqn_forest.py", *settings, "train.checkpoint_every=1", f"run.dir={killed}")
    started = _wait(lambda: (killed / "checkpoint" / "checksums.json").exists()
                    and len(rows(killed / "metrics.csv")) >= 12, proc)
    time.sleep(random.uniform(0.0, 0.5))  # anywhere between two checkpoints, or in the middle of one
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    if not started:
        return False, "the run to kill finished or failed before it could be killed"
    at_kill = len(rows(killed / "metrics.csv"))
    resumed = recipe("eddqn_forest.py", f"resume={killed}")
    if resumed.returncode != 0:
        return False, f"the resume failed: {resumed.stderr[-1000:]}"
    a, b = without_wall_time(rows(work / "whole" / "metrics.csv")), without_wall_time(rows(killed / "metrics.csv"))
    if a != b:
        first = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))
        return False, f"metrics.csv differs from row {first + 1} ({len(a)} vs {len(b)} rows)"
    if _csv_logs(work / "whole") != _csv_logs(killed):
        return False, "the CSV logger's files differ"
    return True, f"{len(a)} identical rows (killed after row {at_kill}), CSV logger files identical"


# --- bad values -------------------------------------------------------------------------------------------------
BAD_VALUES = [  # (recipe, overrides, what the one line must name)
    ("eddqn_forest.py", ["learner.lr=-1"], "learner.lr"),
    ("eddqn_forest.py", ["learner.gamma=abc"], "learner.gamma"),
    ("eddqn_forest.py", ["env.weather=rain"], "env.weather"),
    ("eddqn_forest.py", ["collector.workers=0"], "collector.workers"),
    ("eddqn_forest.py", ["train.max_frames=1.5"], "train.max_frames"),
    ("eddqn_forest.py", ["train.max_frame=5"], "train.max_frame"),
    ("eddqn_forest.py", ["+learner.momentum=0.9"], "momentum"),
    ("eddqn_forest.py", ["algo=rainbow"], "algo"),
    ("eddqn_forest.py", ["+foo=1"], "foo"),
    ("mission.py", [], "checkpoint"),
    ("mission.py", ["checkpoint=runs/none", "seed=abc"], "seed"),
    ("trace_policy.py", [], "checkpoint"),
    ("q_value_decay.py", ["rounds=0"], "rounds"),
    ("q_value_decay.py", ["learner.lr=fast"], "learner.lr"),
]


def check_bad_value(work: Path, name: str, overrides: list[str], key: str) -> Result:
    root = work / ("root-" + "".join(c if c.isalnum() else "_" for c in f"{name}{overrides}"))
    where = [f"run.root={root}"] if name in ("eddqn_forest.py", "q_value_decay.py") else []
    proc = recipe(name, *overrides, *where, timeout=120)
    ok, detail = one_line(proc, key)
    if ok and root.exists():
        return False, f"{detail}, but {root} was made"
    return ok, detail


def check_capped(work: Path) -> Result:
    run = work / "capped"
    proc = recipe("eddqn_forest.py", *TINY, "env.max_steps=100", "train.max_frames=12", f"run.dir={run}")
    if proc.returncode != 0:
        return False, f"rc {proc.returncode}: {proc.stderr[-1000:]}"
    summary = json.loads((run / "summary.json").read_text())
    if summary["episodes"] != 0 or "steps avg -" not in proc.stdout:
        return False, f"summary {summary['episodes']} episodes, stdout {proc.stdout[-300:]!r}"
    return True, "summary.json written with 0 episodes, rc 0"


# --- the script -------------------------------------------------------------------------------------------------
def main(names: list[str]) -> int:
    work = Path(tempfile.mkdtemp(prefix="canopy-faults-"))
    checks: dict[str, Callable[[], Result]] = {}
    base: list[Path] = []

    def damaged(how: str) -> Callable[[], Result]:
        def run() -> Result:
            if not base:
                base.append(make_run(work / "base"))
            return check_damaged(base[0], work, how)
        return run

    for how in ("truncated", "scribbled", "nan"):
        checks[how] = damaged(how)
    checks["second_writer"] = lambda: check_second_writer(work)
    checks["kill_resume"] = lambda: check_kill_resume(work)
    for index, (name, overrides, key) in enumerate(BAD_VALUES):
        checks[f"bad_values:{index}"] = lambda n=name, o=overrides, k=key: check_bad_value(work, n, o, k)
    checks["capped"] = lambda: check_capped(work)
    selected = [c for c in checks if not names or c.split(":")[0] in names]
    failed = 0
    for name in selected:
        try:
            ok, detail = checks[name]()
        except Exception as err:  # a check that crashes is a failure, reported like the others
            ok, detail = False, f"{type(err).__name__}: {err}"
        failed += not ok
        if name.startswith("bad_values"):
            recipe_name, overrides, _ = BAD_VALUES[int(name.split(":")[1])]
            label = f"bad_values {recipe_name} {' '.join(overrides)}".rstrip()
        else:
            label = name
        print(f"{'PASS' if ok else 'FAIL'}  {label}: {detail}", flush=True)
    shutil.rmtree(work, ignore_errors=True)
    print(f"{len(selected) - failed} of {len(selected)} checks passed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
