# Single source of configuration. `dvc exp run` composes this into params.yaml (never edit that file);
# stage scripts read params.yaml. Swap a group with one token, e.g. `dvc exp run -S eval=default`.
defaults:
  - data: default
  - windows: default
  - fields: default
  - patches: default
  - figures: default
  - eval: default
  - predict: default
  - model: default
  - train: default
  - trainer: cpu
  - ablation: all
  - profile: default
  - _self_

