# @package _global_
# A quick check of the whole DAG (`dvc exp run -S profile=smoke`): one tiny epoch per network.
profile_name: smoke
evaluations:                       # one fold: every stage type runs, quickly
  zara1: {benchmark: eth_ucy, dataset: eth_ucy}
figures:
  predictions:
    examples:
      zara1_long: {kind: long, fold: zara1, source_file: crowds_zara01.txt}
train:
  budget:
    env: {max_epochs: 1, train_samples_per_epoch: 128, val_samples: 64}
    inertial: {max_epochs: 1, train_samples_per_epoch: 128, val_samples: 64}
    motion: {max_epochs: 1, train_samples_per_epoch: 128, val_samples: 64}
    speed: {max_epochs: 1, train_samples_per_epoch: 128, val_samples: 64}
    social: {max_epochs: 1, train_samples_per_epoch: 128, val_samples: 64}
    finetune: {max_epochs: 1, train_samples_per_epoch: 128, val_samples: 64}
