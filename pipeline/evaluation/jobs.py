"""The paper's evaluation as resumable jobs: one job per (algorithm, seed) trains the main job's agent, then flies
Tests I–X in the paper's order with the model carried over and learning online (evaluation/protocol.py's `fly`).

A protocol root holds:

    <root>/protocol.json               what every job shares (preset, overrides, tests, mission rules); a root
                                       is never reused for another protocol
    <root>/<algo>-<seed>/              the training run directory (summary.json once training has ended)
    <root>/<algo>-<seed>/sequence/NN-<test>/
                                       mission.json (written last, atomically: the test's completion mark),
                                       mission_row.{md,csv}, mission_route.png, config.yaml, model/ (the weights
                                       the test left, sealed), checkpoint/ (weights + replay; only the newest
                                       test keeps it: it is what the next test starts from)
    <root>/<algo>-<seed>/weather_pairs/D-<test>/
                                       with `weather_draws`: the trained model (not the sequence's) flies F400 clear
                                       and under each weather with the same ε-draw D, frozen, so that the only
                                       difference between the flights of one draw is what the camera sees
    <root>/jobs/<algo>-<seed>/         job.json (the job), job.log, status.json (done / failed and why), .lock

Running a job again continues it: a finished training is not repeated, a killed one resumes from its last
checkpoint (`resume=`), finished tests are skipped, and a killed test is flown again from the checkpoint the
previous test left. So a kill -9 at any moment loses at most one checkpoint interval or one test's flight, and
what had finished stays byte-identical. `run_job` is what every launcher (pipeline/evaluation/launchers.py) runs.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import sys
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path

from pipeline.evaluation.mission import LOOP_LIMIT, RETARGET_FAILED, TEST_SEQUENCE, mission_spec
from pipeline.evaluation.protocol import fly, write_report
from pipeline.training.run_dir import RunDirectoryBusy, RunLock, atomic_write

WEATHER_PAIR_TESTS = ("F400", "s15", "d15", "f15", "s30", "d30", "f30")
WEATHER_PAIR_SEED = 10_000  # draw D flies with seed 10 000 + D, apart from the sequence's seeds
BUSY = 75  # the worker's exit status when another process holds its job (EX_TEMPFAIL): not a failure


@dataclass(frozen=True)
class MissionRules:
    """How each test is flown: the sim mode, the caps, the failed-map rule (pipeline/evaluation/mission.py)."""

    mode: str = "multirotor"  # multirotor (physics, the paper's tests) | computer_vision (teleport, fast)
    max_decision_maps: int = 400  # a test fails when it needs more decision maps than this
    max_steps: int | None = None  # per decision map; None keeps the env's
    loop_limit: int | None = LOOP_LIMIT  # None: the paper's rule (no loop cut)
    retarget_failed: bool = RETARGET_FAILED  # False: the paper's rule
    retarget_stalled: bool = False  # True: set aside T_cells reached without progress too (a wall wider than m̂,
    # envs.navigation); false here because records flown before the rule read as its default; the presets set it
    epsilon: float | None = None  # None: the run's learner.epsilon_mission (0.05, the paper's)
    learn: bool = True  # learn online through the sequence, as the paper's models do
    max_flight_time_s: float | None = None  # a test fails once its simulated flight time passes this (None: no budget)


@dataclass(frozen=True)
class ProtocolJob:
    """One (algorithm, seed) of a protocol root: plain values only, so that any launcher can ship it."""

    root: str
    algo: str
    seed: int
    train_overrides: tuple[str, ...] = ()  # on top of the main job's config (recipes/config/eddqn_forest.yaml)
    tests: tuple[str, ...] = TEST_SEQUENCE
    rules: MissionRules = field(default_factory=MissionRules)
    weather_draws: int = 0  # paired weather flights per weather test (F400 clear and s15…f30, the same ε-draws)
    weather_mode: str = "computer_vision"  # the paired flights' sim mode (the same frames as multirotor, no physics)

    @property
    def name(self) -> str:
        return f"{self.algo}-{self.seed}"

    @property
    def run_dir(self) -> Path:
        return Path(self.root) / self.name

    @property
    def job_dir(self) -> Path:
        return Path(self.root) / "jobs" / self.name

    @property
    def log(self) -> Path:
        return self.job_dir / "job.log"

    def test_dir(self, index: int) -> Path:
        return self.run_dir / "sequence" / f"{index + 1:02d}-{self.tests[index]}"

    def pair_dirs(self) -> list[Path]:
        return [self.run_dir / "weather_pairs" / f"{draw}-{test}" for draw in range(self.weather_draws)
                for test in WEATHER_PAIR_TESTS]

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2) + "\n"

    @classmethod
    def from_json(cls, text: str) -> ProtocolJob:
        values = json.loads(text)
        values["rules"] = MissionRules(**values["rules"])
        values["train_overrides"] = tuple(values["train_overrides"])
        values["tests"] = tuple(values["tests"])
        return cls(**values)


# --- state on disk -------------------------------------------------------------------------------------------
def _write_json(path: Path, value: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, json.dumps(value, indent=2) + "\n")


def training_done(job: ProtocolJob) -> bool:
    return (job.run_dir / "summary.json").is_file()


def finished_tests(job: ProtocolJob) -> int:
    """How many tests of the sequence have finished (in order: a test runs only after the one before)."""
    done = 0
    while done < len(job.tests) and (job.test_dir(done) / "mission.json").is_file():
        done += 1
    return done


def finished_pairs(job: ProtocolJob) -> int:
    return sum((d / "mission.json").is_file() for d in job.pair_dirs())


def job_status(job: ProtocolJob) -> dict:
    """{'state': pending | training | flying | done | failed, ...} as the files say (never a live object)."""
    status_file = job.job_dir / "status.json"
    recorded = json.loads(status_file.read_text()) if status_file.is_file() else {}
    flown = finished_tests(job)
    if flown == len(job.tests) and training_done(job) and finished_pairs(job) == len(job.pair_dirs()):
        return {"state": "done", "tests": flown, **{k: v for k, v in recorded.items() if k != "state"}}
    if recorded.get("state") == "failed":
        return {**recorded, "tests": flown}
    state = "pending" if not job.run_dir.exists() else ("flying" if training_done(job) else "training")
    return {"state": state, "tests": flown}


def mark_failed(job: ProtocolJob, why: str) -> None:
    """Record that `job`'s worker died (the launcher's view: a signal, an exit status), with the log's path."""
    _write_json(job.job_dir / "status.json", {"state": "failed", "why": why, "log": str(job.log)})


# --- running ---------------------------------------------------------------------------------------------------
def _train(job: ProtocolJob) -> None:
    """Train `job`'s agent, or continue a killed training from its last checkpoint."""
    from pipeline.evaluation.greedy import evaluate_training
    from pipeline.evaluation.plots import training_curves
    from pipeline.training.run_config import compose_main
    from pipeline.training.train import train

    if (job.run_dir / "checkpoint").exists() or (job.run_dir / ".checkpoint.previous").exists():
        print(f"[{job.name}] resuming training from {job.run_dir}", flush=True)
        cfg = compose_main([f"resume={job.run_dir}"])
    else:
        if job.run_dir.exists():  # killed before its first checkpoint: nothing to keep
            shutil.rmtree(job.run_dir)
        print(f"[{job.name}] training", flush=True)
        cfg = compose_main([f"algo={job.algo}", f"seed={job.seed}", f"run.dir={job.run_dir}", "run.progress=false",
                            "evaluation.video=false", *job.train_overrides])
    t = train(cfg)
    try:
        evaluate_training(t)
        training_curves(t.run.read_metrics(), t.run.path / "training_curves.png")
        s = t.run.read_summary()
        print(f"[{job.name}] trained: {s['env_steps']} env steps, {s['episodes']} episodes, criterion "
              f"{'reached' if s['reached_criterion'] else 'not reached'}, {s['time_s']:.0f} s", flush=True)
    finally:
        t.close()


def flight(agent, spec, rules: MissionRules, *, mode: str, seed: int, learn: bool):
    """One mission of `spec` under the protocol's caps and failed-map rule (evaluation/protocol.py's `fly`)."""
    return fly(agent, spec, mode=mode, seed=seed, learn=learn, max_decision_maps=rules.max_decision_maps,
               max_steps=rules.max_steps, loop_limit=rules.loop_limit, retarget_failed=rules.retarget_failed,
               retarget_stalled=rules.retarget_stalled,
               epsilon=rules.epsilon, max_flight_time_s=rules.max_flight_time_s)


def _fly(job: ProtocolJob) -> None:
    """Fly the tests not yet flown, from the model the last finished test left (or training's)."""
    from pipeline.training.agent import load_agent

    start = finished_tests(job)
    if start == len(job.tests):
        return
    source = job.test_dir(start - 1) if start else job.run_dir
    _, agent = load_agent(source)
    rules = job.rules
    print(f"[{job.name}] flying {', '.join(job.tests[start:])} from {source}", flush=True)
    for index in range(start, len(job.tests)):
        spec = mission_spec(job.tests[index])
        out = job.test_dir(index)
        if out.exists():  # a test killed in flight: fly it again from the same model
            shutil.rmtree(out)
        report = flight(agent, spec, rules, mode=rules.mode, seed=job.seed + index, learn=rules.learn)
        write_report(report, spec, agent, out, frames=None, save_checkpoint=True, model=True)
        if index:  # the previous test's replay is no longer needed: its weights stay in model/
            shutil.rmtree(job.test_dir(index - 1) / "checkpoint", ignore_errors=True)
        print(f"[{job.name}] {spec.name}: {'success' if report.success else 'failed'}, {report.decision_maps} "
              f"maps, {report.steps} steps, SPL {report.spl:.3f}, sim {report.sim_time_s:.0f} s, wall "
              f"{report.wall_time_s:.0f} s", flush=True)


def _fly_weather_pairs(job: ProtocolJob) -> None:
    """F400 clear and under each weather from the trained model, frozen, draw by draw with the same ε-draws."""
    from pipeline.training.agent import load_agent

    todo = [d for d in job.pair_dirs() if not (d / "mission.json").is_file()]
    if not todo:
        return
    _, agent = load_agent(job.run_dir)
    rules = job.rules
    print(f"[{job.name}] weather pairs: {len(todo)} flights in {job.weather_mode} mode", flush=True)
    for out in todo:
        draw, test = out.name.split("-", 1)
        spec = mission_spec(test)
        shutil.rmtree(out, ignore_errors=True)
        report = flight(agent, spec, rules, mode=job.weather_mode, seed=WEATHER_PAIR_SEED + int(draw), learn=False)
        write_report(report, spec, agent, out, frames=None, save_checkpoint=False)
        print(f"[{job.name}] pair {draw} {test}: {'success' if report.success else 'failed'}, {report.steps} steps, "
              f"SPL {report.spl:.3f}", flush=True)


def run_job(job: ProtocolJob) -> dict:
    """Train (or continue) and fly what is left of `job`; returns its status. One writer per job: a second
    process on the same job is refused (pipeline/training/run_dir.py's lock)."""
    import torch

    job.job_dir.mkdir(parents=True, exist_ok=True)
    lock = RunLock.acquire(job.job_dir, key=f"job {job.name}")
    try:
        torch.set_num_threads(int(os.environ.get("CANOPY_JOB_THREADS", "1")))
        started = time.perf_counter()
        (job.job_dir / "status.json").unlink(missing_ok=True)  # a new attempt
        if not training_done(job):
            _train(job)
        _fly(job)
        _fly_weather_pairs(job)
        status = {"state": "done", "tests": finished_tests(job), "pairs": finished_pairs(job),
                  "wall_s": round(time.perf_counter() - started, 1)}
        _write_json(job.job_dir / "status.json", status)
        return status
    finally:
        lock.release()


@contextlib.contextmanager
def output_to(path: Path):
    """Send this process's stdout and stderr (file descriptors too: pybullet and torch write there) to `path`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    with open(path, "a") as log:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
        try:
            yield
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])


def run_job_logged(job: ProtocolJob) -> dict:
    """`run_job` with its output appended to the job's log; an exception is recorded as the job's failure."""
    with output_to(job.log):
        try:
            return run_job(job)
        except RunDirectoryBusy as err:  # the same job runs elsewhere: not a failure of this one
            print(f"skipped: {err}", flush=True)
            return {"state": "busy"}
        except BaseException as err:
            traceback.print_exc()
            mark_failed(job, f"{type(err).__name__}: {err}")
            raise


if __name__ == "__main__":  # the local launcher's worker: python -m pipeline.evaluation.jobs <job.json>
    try:
        run_job(ProtocolJob.from_json(Path(sys.argv[1]).read_text()))
    except RunDirectoryBusy as err:
        print(f"skipped: {err}", file=sys.stderr)
        sys.exit(BUSY)
    except Exception as err:
        traceback.print_exc()
        print(f"error: {type(err).__name__}: {err}", file=sys.stderr)
        sys.exit(1)
