# N worker processes, each batch from whichever worker is ready (torchrl.collectors.MultiAsyncCollector); each
# worker runs one env seeded from the run's seed. Options and their defaults: pipeline.collection.collectors.OPTIONS
# (sync_every: weights to the workers every N batches; timeout_s: a batch or weight sync taking longer ends the run).
kind: multi_async
workers: 2
