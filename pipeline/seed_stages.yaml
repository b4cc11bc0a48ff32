# The training-seed pipeline (`make seeds`, i.e. `dvc repro seeds/dvc.yaml`; the default `dvc repro` runs only
# the top-level dvc.yaml): every fold of seeds.folds retrained, fine-tuned and evaluated with each seed of
# seeds.training, everything else as the default pipeline, then all seeds summarised with the default
# pipeline's run (train.common.seed) as mean ± sd. The stages run from the repository root (wdir: ..) and
# read its params.yaml; like pipeline/stages.yaml, each lists its data deps, `python -m pipeline.dvc_yaml`
# appends its code. The datasets are the default pipeline's (`dvc repro` first).
vars:
  - ../params.yaml
stages:
  train:
    matrix:
      seed: ${seeds.training}
      fold: ${seeds.folds}
    wdir: ..
    desc: the fold's five networks retrained with another training seed, as train@<fold> trains them
    cmd: python -m pipeline.seed_train --seed ${item.seed} --fold ${item.fold}
    deps:
      - data/fields/${seeds.dataset}
      - data/neighbours/${seeds.dataset}
      - data/patches/${seeds.dataset}
      - data/trajectories/${seeds.dataset}_splits.json
      - data/trajectories/${seeds.dataset}.parquet  # with train.common.time_scales (as stage train)
      - data/raw
    params:
      - seeds.training
      - seeds.folds
      - evaluations
      - train.common
      - train.held_out_val
      - train.env
      - train.inertial
      - train.motion
      - train.speed
      - train.social
      - train.budget.env
      - train.budget.inertial
      - train.budget.motion
      - train.budget.speed
      - train.budget.social
      - trainer
      - fields.${seeds.dataset}.geometry
      - windows.${seeds.dataset}.obs_len
      - windows.${seeds.dataset}.pred_len
      - model.env
      - model.inertial
      - model.motion
      - model.speed
      - model.social
    outs:
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/env.ckpt
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/inertial.ckpt
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/motion.ckpt
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/speed.ckpt
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/social.ckpt
    metrics:
      - seeds/metrics/${item.seed}/train/${item.fold}/env.json:
          cache: false
      - seeds/metrics/${item.seed}/train/${item.fold}/inertial.json:
          cache: false
      - seeds/metrics/${item.seed}/train/${item.fold}/motion.json:
          cache: false
      - seeds/metrics/${item.seed}/train/${item.fold}/speed.json:
          cache: false
      - seeds/metrics/${item.seed}/train/${item.fold}/social.json:
          cache: false
  finetune:
    matrix:
      seed: ${seeds.training}
      fold: ${seeds.folds}
    wdir: ..
    desc: every variant of ablation.variants tuned end to end from the seed's networks, as finetune@<fold> does
    cmd: python -m pipeline.seed_finetune --seed ${item.seed} --fold ${item.fold}
    deps:
      - data/fields/${seeds.dataset}
      - data/neighbours/${seeds.dataset}
      - data/patches/${seeds.dataset}
      - data/trajectories/${seeds.dataset}_splits.json
      - data/trajectories/${seeds.dataset}.parquet
      - data/raw
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/env.ckpt
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/inertial.ckpt
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/motion.ckpt
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/speed.ckpt
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/social.ckpt
    params:
      - seeds.training
      - seeds.folds
      - evaluations
      - ablation
      - train.common
      - train.held_out_val
      - train.finetune
      - train.budget.finetune
      - trainer
      - fields
      - windows
      - model
    outs:
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/finetuned
    metrics:
      - seeds/metrics/${item.seed}/train/${item.fold}/finetune.json:
          cache: false
  evaluate:
    matrix:
      seed: ${seeds.training}
      fold: ${seeds.folds}
    wdir: ..
    desc: seeds.methods on the fold's test targets with the seed's networks
    cmd: python -m pipeline.seed_evaluate --seed ${item.seed} --fold ${item.fold}
    deps:
      - data/windows/${seeds.dataset}.parquet
      - data/trajectories/${seeds.dataset}_splits.json
      - data/fields/${seeds.dataset}
      - data/neighbours/${seeds.dataset}
      - data/patches/${seeds.dataset}
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/env.ckpt
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/inertial.ckpt
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/motion.ckpt
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/speed.ckpt
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/social.ckpt
      - seeds/models/${item.seed}/${seeds.benchmark}/${item.fold}/finetuned
    params:
      - seeds
      - evaluations
      - ablation.variants
      - train.common.seed
      - eval
      - sampler
      - samplers
      - windows
      - fields
      - data
      - model
    metrics:
      - seeds/metrics/${item.seed}/${seeds.benchmark}/${item.fold}.json:
          cache: false
  summary:
    wdir: ..
    desc: every training seed's evaluation (the default pipeline's run and each seed's) -> mean ± sd per method, fold and metric
    cmd: python -m pipeline.seeds_report
    deps:
      - seeds/metrics
      - metrics/${seeds.benchmark}
    params:
      - seeds
      - evaluations
      - train.common.seed
    outs:
      - reports/seeds.json:
          cache: false
      - reports/seeds.md:
          cache: false
