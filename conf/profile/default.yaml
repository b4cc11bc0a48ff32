# @package _global_
# The default profile: all 5 folds x 5 networks + SDD within about an hour on a 2-core CPU.
# Per network: epochs, training samples drawn per epoch (seeded), validation samples (fixed subset).
profile_name: default
# Folds to train and evaluate (DVC stages `train@<fold>`, `finetune@<fold>` and `evaluate@<fold>` each):
# the leave-one-out ETH/UCY folds, SDD TrajNet and SDD under the paper's protocol (raw annotations).
evaluations:
  eth: {benchmark: eth_ucy, dataset: eth_ucy}
  hotel: {benchmark: eth_ucy, dataset: eth_ucy}
  univ: {benchmark: eth_ucy, dataset: eth_ucy}
  zara1: {benchmark: eth_ucy, dataset: eth_ucy}
  zara2: {benchmark: eth_ucy, dataset: eth_ucy}
  trajnet: {benchmark: sdd, dataset: sdd_trajnet}
  paper: {benchmark: sdd, dataset: sdd_raw}
# Cross-dataset pairs (stage `transfer@<pair>`, reports/transfer.md): the ETH/UCY networks of the eth fold
# (trained on every scene filmed at the true 0.4 s: hotel, univ, zara) on SDD's paper-protocol test
# videos, and the SDD TrajNet networks (the SDD fold that predicts ETH/UCY's 12 steps) on each ETH/UCY
# scene's test files. The derived keys come from evaluations.
transfer:
  pairs:
    eth-to-paper: &pair
      train: eth
      test: paper
      train_benchmark: ${evaluations.${.train}.benchmark}
      train_dataset: ${evaluations.${.train}.dataset}
      test_benchmark: ${evaluations.${.test}.benchmark}
      test_dataset: ${evaluations.${.test}.dataset}
    trajnet-to-eth: {<<: *pair, train: trajnet, test: eth}
    trajnet-to-hotel: {<<: *pair, train: trajnet, test: hotel}
    trajnet-to-univ: {<<: *pair, train: trajnet, test: univ}
    trajnet-to-zara1: {<<: *pair, train: trajnet, test: zara1}
    trajnet-to-zara2: {<<: *pair, train: trajnet, test: zara2}
figures:
  predictions:
    examples:
      zara1_long: &example {kind: long, fold: zara1, source_file: crowds_zara01.txt, benchmark: '${evaluations.${.fold}.benchmark}', dataset: '${evaluations.${.fold}.dataset}'}
      eth_turn: {<<: *example, kind: turn, fold: eth, source_file: biwi_eth.txt}
      hotel_long: {<<: *example, kind: long, fold: hotel, source_file: biwi_hotel.txt}
      univ_social: {<<: *example, kind: social, fold: univ, source_file: students003.txt}
      trajnet_long: {<<: *example, kind: long, fold: trajnet, source_file: test/hyang_1.txt}
# Where the training time goes (a forced `dvc repro -f` within 60 minutes on 2 cores), from what validation
# files showed (docs/experiments.md, 2026-12-16): on zara1's val files, 4x the samples and 12 epochs
# lowered the environment and inertial val losses from 3.22 to 3.08 and 1.51 to 1.32, still falling at
# epoch 12, and the single prediction from 0.454/0.975 to 0.446/0.956 m; psi's val along-track error is
# best after its first or second epoch (more epochs overfit); fine-tuning the full model for 6 x 4,096
# samples took zara1's val single prediction from 0.441/0.958 to 0.431/0.924 m, still falling, the
# largest gain per minute. So fine-tuning gets the biggest share (three variants per fold), kappa and phi
# more epochs than before, and motion, psi and rho their earlier budgets with a longer patience. Every
# network's final choice is made on all its val targets (at least 8,000: every s-th in stored order,
# which for ETH/UCY is all of them); each epoch is ranked on 1,000 of them (train.common.val_epoch_samples).
train:
  budget:
    env: {max_epochs: 8, train_samples_per_epoch: 6144, val_samples: 8000, early_stopping_patience: 3}
    inertial: {max_epochs: 8, train_samples_per_epoch: 8192, val_samples: 8000, early_stopping_patience: 3}
    motion: {max_epochs: 6, train_samples_per_epoch: 4096, val_samples: 8000, early_stopping_patience: 3}   # early-stopped on val/rollout_ade
    speed: {max_epochs: 8, train_samples_per_epoch: 8192, val_samples: 8000, early_stopping_patience: 3}
    social: {max_epochs: 4, train_samples_per_epoch: 4096, val_samples: 8000}
    finetune: {max_epochs: 5, train_samples_per_epoch: 3072, val_samples: 8000}   # per variant: full, inertial, no_social
