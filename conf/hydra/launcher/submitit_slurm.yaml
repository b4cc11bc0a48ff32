# A sweep's jobs as one SLURM job array (hydra-submitit-launcher): `--multirun hydra/launcher=submitit_slurm`.
# Hydra merges this file onto the plugin's schema of the same name, which checks every key (SlurmQueueConf);
# each value here can be overridden on the command line, e.g. hydra.launcher.partition=a100. docs/cluster.md.
partition: gpu                     # the cluster's partition (sinfo lists them)
gpus_per_task: 1                   # one GPU for each sweep job (evaluation or training with trainer=gpu)
cpus_per_task: 8
tasks_per_node: 1                  # one process per job; multi-node DDP training is its own srun (docs/cluster.md)
timeout_min: 240                   # SLURM's --time, minutes: a job past it is killed
mem_gb: 64                         # memory per node
array_parallelism: 16              # at most this many jobs of the sweep at once
submitit_folder: ${hydra.sweep.dir}/.submitit/%j   # sbatch scripts, logs and pickled results of each job
