# N worker processes, batches gathered in lock-step (torchrl.collectors.MultiSyncCollector); each worker runs one
# env seeded from the run's seed, collector.frames_per_batch is split evenly across them. Options and their
# defaults: pipeline.collection.collectors.OPTIONS (sync_every: weights to the workers every N batches; timeout_s:
# a batch or weight sync taking longer ends the run with an error).
kind: multi_sync
workers: 2
