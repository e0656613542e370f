"""Where the protocol's jobs run (pipeline/evaluation/jobs.py): local processes, Ray tasks or submitit (Slurm).

Each launcher only starts `run_job` for each job and waits; the resuming, the locks and the results on disk are
the job's. A job whose worker dies (a signal, an exception, a node lost) is marked failed with the path of its log;
the other jobs go on, and the same command later picks it up where it stopped.

Why not hydra's launcher plugins (hydra-joblib-launcher, hydra-ray-launcher, hydra-submitit-launcher): they run a
hydra multirun sweep, one hydra app per sweep point, and have no step after the sweep, where the tables are built
from whatever finished. joblib's loky pool ends the whole sweep when one worker is killed (TerminatedWorkerError),
and the Ray plugin pins Ray releases older than the one the collectors use. Ray tasks and submitit's executors,
used directly, are each a few lines and keep one failure to its job.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from pipeline.evaluation.jobs import BUSY, ProtocolJob, job_status, mark_failed, run_job_logged

LAUNCHERS = ("local", "ray", "submitit")
REPO = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class LauncherConfig:
    """The `launcher:` node of recipes/config/paper_tables.yaml."""

    name: str = "local"  # local | ray | submitit
    workers: int | None = None  # local and local Ray: jobs at once (None: this machine's cores)
    threads_per_job: int = 1  # torch threads (and CPUs asked of Ray and Slurm) per job
    address: str | None = None  # ray: None starts a local Ray; "auto" joins the running cluster
    cluster: str | None = None  # submitit: None = Slurm where sbatch exists, else local; local | slurm | debug
    slurm_partition: str | None = None  # submitit on Slurm
    timeout_min: int = 720  # submitit: a job's wall-clock limit
    mem_gb: int = 12  # submitit: memory per job (an image job's replay holds ~0.6 GB; torch and pybullet more)

    def __post_init__(self) -> None:
        if self.name not in LAUNCHERS:
            raise ValueError(f"launcher.name must be one of {', '.join(LAUNCHERS)}; got {self.name!r}")
        if self.workers is not None and (not isinstance(self.workers, int) or self.workers < 1):
            raise ValueError(f"launcher.workers must be a positive int or null; got {self.workers!r}")
        if not isinstance(self.threads_per_job, int) or self.threads_per_job < 1:
            raise ValueError(f"launcher.threads_per_job must be a positive int; got {self.threads_per_job!r}")


def launch(jobs: Sequence[ProtocolJob], config: LauncherConfig) -> dict[str, dict]:
    """Run `jobs` on `config`'s launcher until each has ended; their statuses by name (jobs.job_status)."""
    if jobs:
        {"local": _local, "ray": _ray, "submitit": _submitit}[config.name](list(jobs), config)
    return {job.name: job_status(job) for job in jobs}


def _job_env(threads: int) -> dict[str, str]:
    path = os.environ.get("PYTHONPATH", "")
    return {**os.environ, "OMP_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads),
            "CANOPY_JOB_THREADS": str(threads), "PYTHONPATH": f"{REPO}{os.pathsep + path if path else ''}",
            "WANDB_MODE": os.environ.get("WANDB_MODE", "offline"), "MPLBACKEND": "Agg"}


def _exit_why(code: int) -> str:
    if code < 0:
        return f"the worker was killed by {signal.Signals(-code).name}"
    return f"the worker exited with status {code}"


def _local(jobs: list[ProtocolJob], config: LauncherConfig) -> None:
    """One `python -m pipeline.evaluation.jobs` process per job, `workers` at a time (a thread waits on each)."""
    env = _job_env(config.threads_per_job)

    def one(job: ProtocolJob) -> None:
        job.job_dir.mkdir(parents=True, exist_ok=True)
        spec = job.job_dir / "job.json"
        spec.write_text(job.to_json())
        with open(job.log, "a") as log:
            code = subprocess.run([sys.executable, "-m", "pipeline.evaluation.jobs", str(spec)], stdout=log,
                                  stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env, cwd=REPO).returncode
        if code not in (0, BUSY):
            mark_failed(job, _exit_why(code))

    with ThreadPoolExecutor(max_workers=config.workers or os.cpu_count() or 1) as pool:
        list(pool.map(one, jobs))


def _ray_job(job: ProtocolJob) -> dict:
    os.environ.update({"WANDB_MODE": os.environ.get("WANDB_MODE", "offline"), "MPLBACKEND": "Agg"})
    return run_job_logged(job)


def _ray(jobs: list[ProtocolJob], config: LauncherConfig) -> None:
    """A Ray task per job (`num_cpus=threads_per_job`, no retries: a rerun of the command resumes instead)."""
    import ray

    owns = not ray.is_initialized()
    if owns:
        threads = str(config.threads_per_job)
        env_vars = {"PYTHONPATH": str(REPO), "CANOPY_JOB_THREADS": threads, "OMP_NUM_THREADS": threads}
        init = dict(address=config.address, include_dashboard=False, log_to_driver=False, ignore_reinit_error=True,
                    logging_level="warning", runtime_env={"env_vars": env_vars})
        if config.address is None:
            init["num_cpus"] = (config.workers or os.cpu_count() or 1) * config.threads_per_job
        ray.init(**init)
    try:
        task = ray.remote(num_cpus=config.threads_per_job, max_retries=0)(_ray_job)
        refs = [(job, task.remote(job)) for job in jobs]
        for job, ref in refs:
            try:
                ray.get(ref)
            except Exception as err:  # RayTaskError (the job raised: recorded by it), WorkerCrashedError, …
                if job_status(job)["state"] != "failed":
                    mark_failed(job, f"the Ray task ended with {type(err).__name__}")
    finally:
        if owns:
            ray.shutdown()


def _submitit(jobs: list[ProtocolJob], config: LauncherConfig) -> None:
    """A submitit job per job (one Slurm array), or local processes / inline with `cluster=local` / `debug`."""
    import submitit

    folder = Path(jobs[0].root) / "jobs" / "submitit"
    executor = submitit.AutoExecutor(folder=folder, cluster=config.cluster)
    params = dict(timeout_min=config.timeout_min, cpus_per_task=config.threads_per_job, mem_gb=config.mem_gb,
                  name="canopy-protocol")
    if config.slurm_partition:
        params["slurm_partition"] = config.slurm_partition
    executor.update_parameters(**params)
    os.environ.setdefault("CANOPY_JOB_THREADS", str(config.threads_per_job))
    with executor.batch():
        submitted = [(job, executor.submit(run_job_logged, job)) for job in jobs]
    for job, sub in submitted:
        try:
            sub.result()
        except Exception as err:
            if job_status(job)["state"] != "failed":
                mark_failed(job, f"the submitit job ended with {type(err).__name__} (its log: {sub.paths.stderr})")
