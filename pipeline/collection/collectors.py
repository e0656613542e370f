"""Collectors by configuration: TorchRL's single-process `Collector`, N local workers (Multi{Sync,Async}Collector), or
workers on many machines (DistributedCollector over torch.distributed, RayCollector over Ray; distributed.py).

Every kind with workers comes wrapped in `GuardedCollector` (collector_guard.py): bounded waits, a one-line
`CollectorError` naming the worker that died and why, and weights sent every `collector.sync_every` batches.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from tensordict.nn import TensorDictModuleBase
from torchrl.collectors import Collector
from torchrl.envs import EnvBase

from envs.checks import check_int, check_number
from pipeline.collection.collector_guard import CollectorError, GuardedCollector, MultiProcessBackend
from pipeline.collection.distributed import BACKENDS, LAUNCHERS, DistributedBackend, RayBackend, has_ray, has_submitit

COLLECTOR_KINDS = ("single", "multi_sync", "multi_async", "distributed", "ray")
_GUARDED = dict(sync_every=1, timeout_s=300.0)
OPTIONS: dict[str, dict[str, Any]] = {  # the collector node's fields beyond kind, workers, frames_per_batch
    "single": {},
    "multi_sync": dict(_GUARDED),
    "multi_async": dict(_GUARDED),
    "distributed": dict(_GUARDED, sync=False, launcher="mp", backend="gloo", tcp_port=None, slurm={}),
    "ray": dict(_GUARDED, sync=False, address=None, cpus_per_worker=1.0, log_to_driver=False, working_dir=None),
}
SYNC_KINDS = ("multi_sync",)  # kinds whose batches stack every worker (plus distributed and ray with sync=true)


def collector_options(kind: str, options: Mapping[str, Any] | None) -> dict[str, Any]:
    """The kind's options with defaults filled in; unknown fields and bad values fail with the allowed ones."""
    allowed = OPTIONS[kind]
    given = {k: v for k, v in dict(options or {}).items() if k not in ("kind", "workers", "frames_per_batch")}
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        names = ", ".join(sorted(allowed)) or "none"
        raise ValueError(f"unknown collector option(s) {', '.join(unknown)} for collector={kind}; allowed: {names}")
    out = {**allowed, **given}
    if "sync_every" in out:
        check_int("collector.sync_every", out["sync_every"], 1)
    for name in ("timeout_s", "cpus_per_worker"):
        check_number(f"collector.{name}", out.get(name, 1.0), positive=True)
    if "sync" in out and not isinstance(out["sync"], bool):
        raise ValueError(f"collector.sync must be true or false; got {out['sync']!r}")
    if kind == "distributed":
        if out["launcher"] not in LAUNCHERS:
            raise ValueError(f"collector.launcher must be one of {', '.join(LAUNCHERS)}; got {out['launcher']!r}")
        if out["backend"] not in BACKENDS:
            raise ValueError(f"collector.backend must be one of {', '.join(BACKENDS)}; got {out['backend']!r}")
        check_int("collector.tcp_port", out["tcp_port"], 1, 65532, nullable=True)
        if not isinstance(out["slurm"], Mapping):
            raise ValueError(f"collector.slurm must be a mapping of submitit parameters; got {out['slurm']!r}")
        if out["launcher"] == "submitit" and not has_submitit():
            raise ValueError("collector.launcher=submitit needs submitit: pip install -e \".[slurm]\"")
    if kind == "ray":
        if not has_ray():
            raise ValueError("collector=ray needs Ray, an optional extra: pip install -e \".[ray]\"")
        for name in ("address", "working_dir"):
            if out[name] is not None and not isinstance(out[name], str):
                raise ValueError(f"collector.{name} must be null or a string; got {out[name]!r}")
        if not isinstance(out["log_to_driver"], bool):
            raise ValueError(f"collector.log_to_driver must be true or false; got {out['log_to_driver']!r}")
    return out


@dataclass(frozen=True)
class CollectorSettings:
    """A collector node checked by `check_collector`: what `collector_from` builds without checking again."""

    kind: str
    workers: int
    frames_per_batch: int
    options: dict[str, Any]  # the kind's options, defaults filled in (`OPTIONS`)


def check_collector(kind: str, workers: int, frames_per_batch: int, options: Mapping[str, Any] | None = None,
                    ) -> CollectorSettings:
    """Every collector setting checked (before a run directory is made)."""
    if kind not in COLLECTOR_KINDS:
        raise ValueError(f"collector.kind must be one of {', '.join(COLLECTOR_KINDS)}; got {kind!r}")
    check_int("collector.workers", workers, 1)
    check_int("collector.frames_per_batch", frames_per_batch, 1)
    opts = collector_options(kind, options)
    if kind == "single" and workers != 1:
        raise ValueError(f"collector=single runs one env; got collector.workers={workers} "
                         "(use collector=multi_sync or multi_async)")
    if (kind in SYNC_KINDS or opts.get("sync")) and frames_per_batch % workers:
        raise ValueError(f"collector.frames_per_batch ({frames_per_batch}) must be a multiple of collector.workers "
                         f"({workers}) when every batch stacks all workers")
    return CollectorSettings(kind, workers, frames_per_batch, opts)


def make_collector(kind: str, env_factory: Callable[[], EnvBase], policy: TensorDictModuleBase, *,
                   frames_per_batch: int, workers: int = 1, seed: int = 0,
                   options: Mapping[str, Any] | None = None):
    """A collector that yields batches of `frames_per_batch` env steps forever (the loop decides when to stop).

    `single` seeds its env with `seed`; with workers, worker i builds its env from `env_factory` in its own process
    and seeds it (and torch's generator there) with `worker_seed(seed, i)`, so a run is reproducible for a given
    kind and worker count. `options` are the rest of the config's collector node (see `OPTIONS` and
    recipes/config/collector/*.yaml).

    Resume is exact only for `single`: the checkpoint then holds its env's record and carrier
    (pipeline/training/env_replay.py). Workers of the other kinds live in other processes; a resumed run starts them
    afresh from the run's seed, so the learner continues exactly but the episodes in progress are dropped and
    the data collected afterwards differs from an uninterrupted run's.
    """
    return collector_from(check_collector(kind, workers, frames_per_batch, options), env_factory, policy, seed=seed)


def collector_from(settings: CollectorSettings, env_factory: Callable[[], EnvBase], policy: TensorDictModuleBase, *,
                   seed: int):
    """`make_collector` for settings already checked (the training build checks them before the run directory)."""
    kind, workers, frames_per_batch, opts = settings.kind, settings.workers, settings.frames_per_batch, settings.options
    if kind == "single":
        collector = Collector(env_factory, policy, frames_per_batch=frames_per_batch, total_frames=-1, device="cpu",
                              storing_device="cpu")
        collector.set_seed(seed)
        return collector
    args = (env_factory, policy)
    sizes = dict(frames_per_batch=frames_per_batch, workers=workers, seed=seed)
    if kind in ("multi_sync", "multi_async"):
        backend = MultiProcessBackend(kind, *args, **sizes)
    elif kind == "distributed":
        backend = DistributedBackend(*args, **sizes, sync=opts["sync"], launcher=opts["launcher"],
                                     backend=opts["backend"], tcp_port=opts["tcp_port"], slurm=opts["slurm"])
    else:
        backend = RayBackend(*args, **sizes, sync=opts["sync"], address=opts["address"],
                             cpus_per_worker=opts["cpus_per_worker"], log_to_driver=opts["log_to_driver"],
                             working_dir=opts["working_dir"])
    return GuardedCollector(backend, policy, sync_every=opts["sync_every"], timeout_s=float(opts["timeout_s"]))


__all__ = ["COLLECTOR_KINDS", "OPTIONS", "CollectorError", "CollectorSettings", "check_collector", "collector_from",
           "collector_options", "make_collector"]
