# Workers as Ray actors (torchrl.collectors.distributed.RayCollector) on a Ray cluster or a local Ray. Needs the
# optional extra: pip install -e ".[ray]". Learner, replay and checkpoints stay in this process (the Ray driver).
# Options and their defaults: pipeline.collection.collectors.OPTIONS (sync, sync_every, timeout_s; address: null
# starts a local Ray, auto the cluster this node joined, ray://head:10001 Ray Client; cpus_per_worker;
# log_to_driver: the actors' output here; working_dir: shipped to the actors, null: canopy installed on every node).
kind: ray
workers: 2                   # Ray actors, one env each, seeded from the run's seed
