# N worker processes, each batch from whichever worker is ready (torchrl.collectors.MultiAsyncCollector).
kind: multi_async
workers: 2
frames_per_batch: 32
