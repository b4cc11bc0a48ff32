# Hydra multirun ablations over the DVC-produced checkpoints and tensors (not a DVC stage):
#   python -m pipeline.sweep --multirun switch=inertial,no_social,full fold=eth,hotel,univ,zara1,zara2 hydra/launcher=joblib
# Outputs go to the git-ignored outputs/sweeps/; MLflow gets one parent run per sweep and a child per job.
defaults:
  - config
  - switch: full
  - _self_

fold: eth
report_test: false  # true: also score the test files (logged as test/..., tagged test_reported); the objective stays validation
hydra:
  run:
    dir: outputs/sweeps/single/${fold}-${switch.name}
  sweep:
    dir: outputs/sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}-${fold}-${switch.name}
  callbacks:
    mlflow_parent:
      _target_: potential_field.evaluation.sweep.MlflowSweepParent
