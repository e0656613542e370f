"""Collectors by configuration: TorchRL's single-process `Collector` or N workers (Multi{Sync,Async}Collector)."""

from __future__ import annotations

from collections.abc import Callable

from tensordict.nn import TensorDictModuleBase
from torchrl.collectors import Collector, MultiAsyncCollector, MultiSyncCollector
from torchrl.envs import EnvBase

COLLECTOR_KINDS = ("single", "multi_sync", "multi_async")


def make_collector(kind: str, env_factory: Callable[[], EnvBase], policy: TensorDictModuleBase, *,
                   frames_per_batch: int, workers: int = 1, seed: int = 0):
    """A collector that yields batches of `frames_per_batch` env steps forever (the loop decides when to stop).

    Every worker's env is seeded from `seed` (TorchRL gives worker i the seed that `set_seed` chains from it),
    so a run is reproducible for a given kind and worker count.
    """
    if kind not in COLLECTOR_KINDS:
        raise ValueError(f"collector.kind must be one of {', '.join(COLLECTOR_KINDS)}; got {kind!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"collector.workers must be a positive int; got {workers!r}")
    if isinstance(frames_per_batch, bool) or not isinstance(frames_per_batch, int) or frames_per_batch < 1:
        raise ValueError(f"collector.frames_per_batch must be a positive int; got {frames_per_batch!r}")
    common = dict(frames_per_batch=frames_per_batch, total_frames=-1, device="cpu", storing_device="cpu")
    if kind == "single":
        if workers != 1:
            raise ValueError(f"collector=single runs one env; got collector.workers={workers} "
                             "(use collector=multi_sync or multi_async)")
        collector = Collector(env_factory, policy, **common)
    else:
        cls = MultiSyncCollector if kind == "multi_sync" else MultiAsyncCollector
        collector = cls([env_factory] * workers, policy, **common)
    collector.set_seed(seed)
    return collector
