# Hydra multirun training sweep (not a DVC stage): for each override, retrain networks of one fold, then evaluate:
#   python -m pipeline.train_sweep --multirun fold=zara1 train.common.lr=1e-3,3e-4 hydra/launcher=submitit_slurm
# Reads data/ and the fold's models/ (run `dvc repro` first); each job trains into its own folder of the
# git-ignored outputs/train_sweeps/. MLflow: one parent run per sweep, a child per job and method.
defaults:
  - config
  - _self_

fold: eth
report_test: false  # true: also score the test files (logged as test/..., tagged test_reported); the objective stays validation
train_sweep:
  nets: [env, inertial, motion, speed, social, finetune]  # retrained, in this order; the others are the fold's models/ checkpoints
  methods: [pf, pf_stagewise, cvm]                         # evaluated with the job's networks (names as in eval.methods)
hydra:
  run:
    dir: outputs/train_sweeps/single/${fold}
  sweep:
    dir: outputs/train_sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}-${fold}
  callbacks:
    mlflow_parent:
      _target_: potential_field.evaluation.sweep.MlflowSweepParent
