# Workers as Ray actors (torchrl.collectors.distributed.RayCollector) on a Ray cluster or a local Ray. Needs the
# optional extra: pip install -e ".[ray]". Learner, replay and checkpoints stay in this process (the Ray driver).
kind: ray
workers: 2                   # Ray actors, one env each, seeded from the run's seed
frames_per_batch: 32         # env steps per batch (split evenly across the workers when sync is true)
sync: false                  # true: every batch stacks all workers (lock-step, reproducible); false: first ready
sync_every: 1                # send the learner's weights to the workers every N batches
timeout_s: 300               # start-up, a batch or a weight sync taking longer than this ends the run with an error
address: null                # null: start a local Ray; auto: the cluster this node joined; ray://head:10001: Ray Client
cpus_per_worker: 1           # CPUs Ray reserves for each actor (actors wait for free CPUs on the cluster)
log_to_driver: false         # print the actors' stdout/stderr here (TorchRL prints the policy once per actor)
working_dir: null            # ship this directory to the actors (Ray runtime_env); null: canopy installed on every node
