# @package _global_
# The default profile: all 5 folds x 5 networks + SDD within about an hour on a 2-core CPU.
# Per network: epochs, training samples drawn per epoch (seeded), validation samples (fixed subset).
profile_name: default
# Folds to train and evaluate (one DVC stage `train_<net>@<fold>` per network and `evaluate@<fold>`):
# the leave-one-out ETH/UCY folds, SDD TrajNet and SDD under the paper's protocol (raw annotations).
evaluations:
  eth: {benchmark: eth_ucy, dataset: eth_ucy}
  hotel: {benchmark: eth_ucy, dataset: eth_ucy}
  univ: {benchmark: eth_ucy, dataset: eth_ucy}
  zara1: {benchmark: eth_ucy, dataset: eth_ucy}
  zara2: {benchmark: eth_ucy, dataset: eth_ucy}
  trajnet: {benchmark: sdd, dataset: sdd_trajnet}
  paper: {benchmark: sdd, dataset: sdd_raw}
figures:
  predictions:
    examples:
      zara1_long: {kind: long, fold: zara1, source_file: crowds_zara01.txt}
      eth_turn: {kind: turn, fold: eth, source_file: biwi_eth.txt}
      hotel_long: {kind: long, fold: hotel, source_file: biwi_hotel.txt}
      univ_social: {kind: social, fold: univ, source_file: students003.txt}
train:
  budget:
    env: {max_epochs: 6, train_samples_per_epoch: 6144, val_samples: 1024}
    inertial: {max_epochs: 6, train_samples_per_epoch: 8192, val_samples: 1024}
    motion: {max_epochs: 6, train_samples_per_epoch: 4096, val_samples: 1024}   # early-stopped on val/rollout_ade
    speed: {max_epochs: 8, train_samples_per_epoch: 8192, val_samples: 1024}
    social: {max_epochs: 4, train_samples_per_epoch: 4096, val_samples: 1024}
    finetune: {max_epochs: 6, train_samples_per_epoch: 4096, val_samples: 8000}
