# One env in the learner's process (torchrl.collectors.Collector): MainConfig.collector's default, kind single,
# one worker, 32 env steps per collected batch (collector.frames_per_batch).
