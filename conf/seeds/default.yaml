# The training-seed spread (`make seeds`, seeds/dvc.yaml; outside the default `dvc repro`): each fold of
# `folds` retrained with every seed of `training` (train.common.seed is the default pipeline's run, so
# it is not repeated here), evaluated on the same targets, and summarised as mean ± sd in reports/seeds.md.
training: [1, 2]
benchmark: eth_ucy
dataset: eth_ucy
folds: [eth, hotel, univ, zara1, zara2]   # keys of evaluations of that benchmark and dataset
methods: [cvm, cvm_s, pf, pf_inertial, pf_no_social]   # evaluated per seed (pf with every sampler of samplers)
compare:   # pairs (a, b): the spread of a - b; a win only when one is lower on every seed
  - [pf, cvm]
  - [pf, pf_no_social]
  - [pf, pf_inertial]
  - [pf_no_social, cvm]
