# @package _global_
# A quick check of the whole DAG (`dvc exp run -S profile=smoke`): one tiny epoch per network, and the
# example generic dataset (conf/data/zara_generic.yaml) end to end, both ways across.
defaults:
  - override /data: [default, zara_generic]
profile_name: smoke
evaluations:                       # one ETH/UCY fold (and zara_generic's own): every stage type runs, quickly
  zara1: {benchmark: eth_ucy, dataset: eth_ucy}
transfer:
  pairs:
    zara1-to-zara_generic: &pair
      train: zara1
      test: zara_generic
      train_benchmark: ${evaluations.${.train}.benchmark}
      train_dataset: ${evaluations.${.train}.dataset}
      test_benchmark: ${evaluations.${.test}.benchmark}
      test_dataset: ${evaluations.${.test}.dataset}
    zara_generic-to-zara1: {<<: *pair, train: zara_generic, test: zara1}
seeds:
  folds: [zara1]                   # the seeds pipeline retrains the one ETH/UCY fold
robustness:
  folds: [zara1]                   # and the robustness check reads its validation files
figures:
  predictions:
    examples:
      zara1_long: &example {kind: long, fold: zara1, source_file: crowds_zara01.txt, benchmark: '${evaluations.${.fold}.benchmark}', dataset: '${evaluations.${.fold}.dataset}'}
train:
  budget:
    env: {max_epochs: 1, train_samples_per_epoch: 128, val_samples: 64}
    inertial: {max_epochs: 1, train_samples_per_epoch: 128, val_samples: 64}
    motion: {max_epochs: 1, train_samples_per_epoch: 128, val_samples: 64}
    speed: {max_epochs: 1, train_samples_per_epoch: 128, val_samples: 64}
    social: {max_epochs: 1, train_samples_per_epoch: 128, val_samples: 64}
    finetune: {max_epochs: 1, train_samples_per_epoch: 128, val_samples: 64}
