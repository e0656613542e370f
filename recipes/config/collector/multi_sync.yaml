# N worker processes, batches gathered in lock-step (torchrl.collectors.MultiSyncCollector).
kind: multi_sync
workers: 2
frames_per_batch: 32
