"""Collection: the collectors by configuration (`collectors`: single, multi_sync, multi_async; `distributed`:
torch.distributed and Ray) over envs from `envs.EnvFactory`, those with workers behind one guard
(`collector_guard`), each worker's env seeded and reporting its failure (`worker_env`).

TorchRL behaviours worked around for collection, checked against torchrl 0.15.0 (recheck each on an upgrade):

- `TransformedEnv.set_seed` seeds only the base env: the envs every collector builds (`envs.EnvFactory`, a
  `WeatherSeededEnv` in envs/factory.py) seed the weather's particles too, so that each worker draws its own.
- Collectors with workers wait on them without a bound: their constructors rendezvous with the workers, a
  torch.distributed `update_policy_weights_` whose weights do not match waits for an acknowledgement forever, the
  async distributed loop polls a dead rank's status forever. `collector_guard` runs each such call in a helper
  thread with a deadline (`construct_apart` splits `__new__` from `__init__`, so that a worker dying while the
  constructor waits for it is seen and named).
- `MultiCollector.shutdown` leaves its weight-sync schemes' multiprocessing queues (a feeder thread each) open:
  `collector_guard.shutdown_schemes` shuts the schemes (the collector's private `_weight_sync_schemes`) down.
- The async `DistributedCollector` asks each rank "done yet?" back to back: `distributed.PoliteStore` wraps the
  collector's private `_store` to sleep half a millisecond on a "not yet", and at shutdown marks dead ranks done.
- The distributed and Ray collectors stop when `frames < total_frames`, so -1 ("endless" elsewhere) yields
  nothing: `distributed.ENDLESS` is an unreachable count instead.
- `bool()` of an endless `Collector` raises (its `__len__` is infinite), which kills a Ray actor while Ray stores a
  failed task's exception: `distributed.RayWorkerCollector` is always truthy.
- A worker that dies takes the cause with it: `worker_env.WorkerEnvFactory` wraps the worker env's `_step` and
  `_reset` (instance attributes shadowing `EnvBase`'s methods; 0.15 has no public hook around them) to leave a
  one-line note before the exception propagates.

Everything else goes through TorchRL's public API (`Collector`, `MultiSyncCollector`, `MultiAsyncCollector`,
`DistributedCollector`, `RayCollector`, `SharedMemWeightSyncScheme`, `update_policy_weights_`, `shutdown`).
"""
