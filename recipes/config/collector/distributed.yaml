# Workers as torch.distributed ranks (torchrl.collectors.distributed.DistributedCollector): processes on this
# machine (launcher: mp, loopback) or Slurm jobs (launcher: submitit). Learner, replay and checkpoints stay here.
kind: distributed
workers: 2                   # collector ranks, one env each, seeded from the run's seed; on Slurm, one job each
frames_per_batch: 32         # env steps per batch (split evenly across the workers when sync is true)
sync: false                  # true: every batch stacks all workers (lock-step, reproducible); false: first ready
sync_every: 1                # send the learner's weights to the workers every N batches
timeout_s: 300               # start-up, a batch or a weight sync taking longer than this ends the run with an error
launcher: mp                 # mp: processes on this machine; submitit: Slurm jobs (pip install -e ".[slurm]")
backend: gloo                # torch.distributed backend; gloo carries CPU tensors (collection runs on CPUs)
tcp_port: null               # rendezvous port on this machine (the next two are used too); null: a free one
slurm:                       # submitit's executor parameters, used with launcher=submitit
  slurm_partition: train     # partition the worker jobs go to
  timeout_min: 60            # wall-time limit of each worker job (minutes): longer than the run
  slurm_cpus_per_task: 2     # CPUs per worker job (the env renders on one, the policy acts on another)
  slurm_gpus_per_node: 0     # collection needs no GPU
