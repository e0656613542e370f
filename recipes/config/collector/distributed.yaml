# Workers as torch.distributed ranks (torchrl.collectors.distributed.DistributedCollector): processes on this
# machine (launcher: mp, loopback) or Slurm jobs (launcher: submitit, pip install -e ".[slurm]"). Learner, replay
# and checkpoints stay here. Options and their defaults: pipeline.collection.collectors.OPTIONS (sync: every batch
# stacks all workers; sync_every; timeout_s; launcher; backend: gloo carries CPU tensors; tcp_port: null, a free one).
kind: distributed
workers: 2                   # collector ranks, one env each, seeded from the run's seed; on Slurm, one job each
slurm:                       # submitit's executor parameters, used with launcher=submitit
  slurm_partition: train     # partition the worker jobs go to
  timeout_min: 60            # wall-time limit of each worker job (minutes): longer than the run
  slurm_cpus_per_task: 2     # CPUs per worker job (the env renders on one, the policy acts on another)
  slurm_gpus_per_node: 0     # collection needs no GPU
