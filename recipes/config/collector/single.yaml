# One env in the learner's process (torchrl.collectors.Collector).
kind: single
workers: 1
frames_per_batch: 32         # env steps per collected batch
