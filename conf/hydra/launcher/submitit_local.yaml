# The sweep's jobs as local subprocesses through submitit (the same pickled job and result files as on
# SLURM, without a scheduler): `--multirun hydra/launcher=submitit_local`. Checked against the plugin's
# schema of the same name (LocalQueueConf). Every job starts at once; tests/test_cluster.py runs it.
gpus_per_node: 0                   # CUDA_VISIBLE_DEVICES of each job: none (GPUs 0..n-1 for n)
timeout_min: 60                    # a job past it is killed
submitit_folder: ${hydra.sweep.dir}/.submitit/%j   # pickled job, result and logs of each job
