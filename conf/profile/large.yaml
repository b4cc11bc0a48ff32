# @package _global_
# The large profile (`dvc exp run -S profile=large`): NEEDS A GPU. The paper's 64 x 64 grid of 0.375 m
# cells (the same 24 m x 24 m patch as the default 32 x 32 of 0.75 m), wider networks, every training
# and validation sample in each of 2x to 5x the default profile's epochs, all folds. It selects the one-GPU
# trainer (conf/trainer/gpu.yaml) itself; `-S trainer=ddp` still overrides that. Every stage from
# `label` on reruns, since the grid changes the labels, patches and networks.
defaults:
  - override /trainer: gpu
profile_name: large
evaluations:                       # as the default profile: the 5 ETH/UCY folds, SDD TrajNet and SDD raw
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
fields:                            # 64 x 64 cells of 0.375 m; the agent 9 m from the left edge, at mid-height
  eth_ucy:
    geometry: {height_cells: 64, width_cells: 64, metres_per_cell: 0.375, agent_col: 24.0, agent_row: 32.0}
    width_cells: 3.0               # the same 1.125 m trajectory width, in the smaller cells
  sdd_trajnet:
    geometry: {height_cells: 64, width_cells: 64, metres_per_cell: 0.375, agent_col: 24.0, agent_row: 32.0}
    width_cells: 3.0
  sdd_raw:
    geometry: {height_cells: 64, width_cells: 64, metres_per_cell: 0.375, agent_col: 24.0, agent_row: 32.0}
    width_cells: 3.0
data:                              # a pixel per patch cell: scene images of at least 64 x 64 pixels
  eth_ucy: {scene_checks: {min_image_px: 64}}
  sdd_trajnet: {scene_checks: {min_image_px: 64}}
  sdd_raw: {scene_checks: {min_image_px: 64}}
model:                             # twice the default widths; U-Nets one level deeper, so their bottom is
  env: {base_width: 16, depth: 4}  # 2 x 2 cells as at the default grid (64 / (stem_stride 2 * 2**4) = 2)
  inertial: {hidden: [256], start_channels: 64, min_width: 16}   # n_up 4: a 4 x 4 start grid
  motion:
    zeta: {base_width: 16, depth: 4}
    chi: {hidden: 16}
  speed: {base_width: 16, depth: 4, hidden: [128]}
  social: {base_width: 16, depth: 4}
train:
  common:
    early_stopping_patience: 5     # the longer runs: stop after 5 epochs without a better validation number
  motion: {rollout_weight: 8.0}    # the default weight per metre: the rollout ADE in cells doubles at 0.375 m cells
  speed: {rollout_weight: 8.0}
  budget:                          # 1000000000 samples: every sample of the fold's files (the sampler clips it)
    env: {max_epochs: 40, train_samples_per_epoch: 1000000000, val_samples: 1000000000}
    inertial: {max_epochs: 40, train_samples_per_epoch: 1000000000, val_samples: 1000000000}
    motion: {max_epochs: 24, train_samples_per_epoch: 1000000000, val_samples: 1000000000}
    speed: {max_epochs: 32, train_samples_per_epoch: 1000000000, val_samples: 1000000000}
    social: {max_epochs: 16, train_samples_per_epoch: 1000000000, val_samples: 1000000000}
    finetune: {max_epochs: 12, train_samples_per_epoch: 1000000000, val_samples: 1000000000}
