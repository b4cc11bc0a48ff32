# Single source of configuration. `dvc exp run` composes this into params.yaml (never edit that file);
# stage scripts read params.yaml. Swap a group with one token, e.g. `dvc exp run -S eval=default`.
defaults:
  - data: default
  - windows: default
  - fields: default
  - patches: default
  - figures: default
  - eval: default
  - model: default
  - train: default
  - trainer: cpu
  - profile: default
  - _self_

seed: 0
# Evaluation runs, one DVC stage `evaluate@<fold>` each: the leave-one-out ETH/UCY folds and SDD TrajNet.
evaluations:
  eth: {benchmark: eth_ucy, dataset: eth_ucy}
  hotel: {benchmark: eth_ucy, dataset: eth_ucy}
  univ: {benchmark: eth_ucy, dataset: eth_ucy}
  zara1: {benchmark: eth_ucy, dataset: eth_ucy}
  zara2: {benchmark: eth_ucy, dataset: eth_ucy}
  trajnet: {benchmark: sdd, dataset: sdd_trajnet}
