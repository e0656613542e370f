# N worker processes, batches gathered in lock-step (torchrl.collectors.MultiSyncCollector).
kind: multi_sync
workers: 2                   # worker processes on this machine, one env each, seeded from the run's seed
frames_per_batch: 32         # env steps per collected batch (split evenly across the workers)
sync_every: 1                # send the learner's weights to the workers every N batches
timeout_s: 300               # a batch or weight sync taking longer than this ends the run with an error
