# The paper's evaluation with trained agents: one job per (algorithm, seed) trains the main job's agent, then flies
# Tests I-X in the paper's order learning online; the tables are built from whatever has finished. The same
# command run again continues where it stopped. `python recipes/paper_tables.py preset=standard`.
defaults:
  - preset: quick
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

algos: [dqn, ddqn, drqn100, drqn1000, eddqn]
seeds: null                  # null: the preset's seeds; e.g. seeds=[0] for one seed of every algorithm
tests: [F100, F400, s15, d15, f15, s30, d30, f30, P400, S400]
root: null                   # the protocol's directory; default runs/paper_tables-<preset> (a rerun continues it)
tables_only: false           # build the tables from what has finished, run nothing
progress: true               # print each job's state as it ends

launcher:                    # where the jobs run (pipeline/evaluation/launchers.py, docs/distributed.md)
  name: local                # local (processes on this machine) | ray | submitit (Slurm)
  workers: null              # local and local Ray: jobs at once (null: this machine's cores)
  threads_per_job: 1         # torch threads, and the CPUs asked of Ray and Slurm, per job
  address: null              # ray: null starts a local Ray; auto joins the running cluster
  cluster: null              # submitit: null = Slurm where sbatch exists, else local processes; local | slurm | debug
  slurm_partition: null      # submitit on Slurm
  timeout_min: 720           # submitit: a job's wall-clock limit
  mem_gb: 12                 # submitit: memory per job

hydra:
  run:
    dir: .
  output_subdir: null
