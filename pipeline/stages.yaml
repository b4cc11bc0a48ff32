# The pipeline: ingest -> windows -> label -> neighbours -> patches -> train -> finetune -> evaluate ->
# report, with transfer, fields_report and the figure stages (figures, training_curves, prediction_figures,
# social_figure) beside them. Every stage lists exactly the params keys and code it reads, so a change
# reruns only what it affects. params.yaml is composed from conf/.
# Here each stage lists its data deps only: `python -m pipeline.dvc_yaml` appends the code it imports.
# The stages' cost records (records/stages/, records/train/: timings) are written beside the outputs,
# not declared as outputs, so a rerun with byte-identical results leaves dvc.lock unchanged.
stages:
  ingest:
    foreach: ${datasets}  # the keys of data: the three built-in datasets and any of your own (conf/data/<name>.yaml)
    do:
      desc: raw files -> validated Parquet trajectories and split definitions
      cmd: python -m pipeline.ingest --dataset ${item}
      deps:
        - data/raw
      params:
        - data.${item}
      outs:
        - data/trajectories/${item}.parquet
        - data/trajectories/${item}_rows.parquet  # each agent step's content hash: the overlap checks (data/overlap.py)
        - data/trajectories/${item}_splits.json:
            cache: false  # committed: the fold definitions (SDD raw: the seeded video split)
            persist: true  # kept while ingest runs: it stops if the split would change (data.<dataset>.regenerate_splits)
  windows:
    foreach: ${datasets}  # the keys of data: the three built-in datasets and any of your own (conf/data/<name>.yaml)
    do:
      desc: trajectories -> benchmark windows (targets and their neighbours), once per source file
      cmd: python -m pipeline.windows --dataset ${item}
      deps:
        - data/trajectories/${item}.parquet
      params:
        - windows.${item}
        - data.${item}.frames_per_step
        - data.${item}.root
      outs:
        - data/windows/${item}.parquet
  label:
    foreach: ${datasets}  # the keys of data: the three built-in datasets and any of your own (conf/data/<name>.yaml)
    do:
      desc: windows -> per-target inertial field, neighbours' field B and motion targets (agent frame)
      cmd: python -m pipeline.label --dataset ${item}
      deps:
        - data/windows/${item}.parquet
      params:
        - fields.${item}
        - windows.${item}.obs_len
        - windows.${item}.pred_len
        - data.${item}.seconds_per_step
      outs:
        - data/fields/${item}
  neighbours:
    foreach: ${datasets}  # the keys of data: the three built-in datasets and any of your own (conf/data/<name>.yaml)
    do:
      desc: windows -> every target's nearest neighbours at the last observed step (agent frame), the social network's input
      cmd: python -m pipeline.neighbours --dataset ${item}
      deps:
        - data/windows/${item}.parquet
        - data/fields/${item}
      params:
        - fields.${item}.neighbour_radius_m
        - model.social.max_neighbours
        - windows.${item}.obs_len
        - windows.${item}.pred_len
      outs:
        - data/neighbours/${item}
  patches:
    foreach: ${datasets}  # the keys of data: the three built-in datasets and any of your own (conf/data/<name>.yaml)
    do:
      desc: rotated scene patches of every target, and the environment training set (left -> right pieces)
      cmd: python -m pipeline.patches --dataset ${item}
      deps:
        - data/fields/${item}
        - data/trajectories/${item}.parquet
        - data/trajectories/${item}_splits.json
        - data/raw
      params:
        - fields.${item}
        - patches.${item}
        - data.${item}
      outs:
        - data/patches/${item}
  figures:
    desc: Figure-3-style pictures of the stored fields (docs/figures/fields/*.png); the dashboard logs them into MLflow
    cmd: python -m pipeline.figures
    deps:
      - data/fields
      - data/patches
      - data/windows
      - data/trajectories
    params:
      - figures.fields
      - fields
      - windows
    outs:
      - docs/figures/fields:
          cache: false
  train:
    foreach: ${evaluations}
    do:
      desc: "train the fold's five networks in one process, in the paper's order, each on the frozen ones it reads: the environment network kappa on the environment set, the inertial network phi, the motion networks zeta_I, zeta_X and the fusion chi, the speed network psi, the social network rho on the residual of the rest (model selection on the fold's val files)"
      cmd: python -m pipeline.train --fold ${key}
      deps:
        - data/fields/${item.dataset}
        - data/neighbours/${item.dataset}
        - data/patches/${item.dataset}
        - data/trajectories/${item.dataset}_splits.json
        - data/trajectories/${item.dataset}.parquet  # with train.common.time_scales: the training files' time-scaled copies are built from it
        - data/raw  # and the copies' patches from the scene images
      params:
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
        - fields.${item.dataset}.geometry
        - windows.${item.dataset}.obs_len
        - windows.${item.dataset}.pred_len
        - model.env
        - model.inertial
        - model.motion
        - model.speed
        - model.social
      outs:
        - models/${item.benchmark}/${key}/env.ckpt
        - models/${item.benchmark}/${key}/inertial.ckpt
        - models/${item.benchmark}/${key}/motion.ckpt
        - models/${item.benchmark}/${key}/speed.ckpt
        - models/${item.benchmark}/${key}/social.ckpt
      metrics:
        - metrics/train/${key}/env.json:
            cache: false
        - metrics/train/${key}/inertial.json:
            cache: false
        - metrics/train/${key}/motion.json:
            cache: false
        - metrics/train/${key}/speed.json:
            cache: false
        - metrics/train/${key}/social.json:
            cache: false
  finetune:
    foreach: ${evaluations}
    do:
      desc: tune zeta_I, zeta_X, chi, psi (and rho) end to end through the rollout from the stage-wise networks, one model per variant of ablation.variants (model selection on the fold's val files)
      cmd: python -m pipeline.finetune --fold ${key}
      deps:
        - data/fields/${item.dataset}
        - data/neighbours/${item.dataset}
        - data/patches/${item.dataset}
        - data/trajectories/${item.dataset}_splits.json
        - data/trajectories/${item.dataset}.parquet  # with train.common.time_scales (as train)
        - data/raw
        - models/${item.benchmark}/${key}/env.ckpt
        - models/${item.benchmark}/${key}/inertial.ckpt
        - models/${item.benchmark}/${key}/motion.ckpt
        - models/${item.benchmark}/${key}/speed.ckpt
        - models/${item.benchmark}/${key}/social.ckpt
      params:
        - ablation
        - train.common
        - train.held_out_val
        - train.finetune
        - train.budget.finetune
        - trainer
        - fields.${item.dataset}.geometry
        - windows.${item.dataset}.obs_len
        - windows.${item.dataset}.pred_len
        - model
      outs:
        - models/${item.benchmark}/${key}/finetuned
      metrics:
        - metrics/train/${key}/finetune.json:
            cache: false
  training_curves:
    desc: each fold's learning curves from its training histories (docs/figures/training/<fold>.png); the dashboard logs them into MLflow
    cmd: python -m pipeline.training_curves
    deps:
      - metrics/train
    params:
      - evaluations
    outs:
      - docs/figures/training:
          cache: false
  evaluate:
    foreach: ${evaluations}
    do:
      desc: baselines and the potential-field methods on the fold's test targets -> metrics
      cmd: python -m pipeline.evaluate --benchmark ${item.benchmark} --fold ${key} --dataset ${item.dataset}
      deps:
        - data/windows/${item.dataset}.parquet
        - data/trajectories/${item.dataset}_splits.json
        - data/fields/${item.dataset}
        - data/neighbours/${item.dataset}
        - data/patches/${item.dataset}
        - models/${item.benchmark}/${key}/env.ckpt
        - models/${item.benchmark}/${key}/inertial.ckpt
        - models/${item.benchmark}/${key}/motion.ckpt
        - models/${item.benchmark}/${key}/speed.ckpt
        - models/${item.benchmark}/${key}/social.ckpt
        - models/${item.benchmark}/${key}/finetuned
      params:
        - ablation.variants
        - eval
        - sampler
        - samplers
        - windows.${item.dataset}.obs_len
        - windows.${item.dataset}.pred_len
        - fields.${item.dataset}.geometry
        - data.${item.dataset}
        - model
      metrics:
        - metrics/${item.benchmark}/${key}.json:
            cache: false
  transfer:
    foreach: ${transfer.pairs}
    do:
      desc: a fold's trained networks on another dataset's test targets (zero-shot, another camera), with every baseline on the same targets -> metrics
      cmd: python -m pipeline.transfer --pair ${key}
      deps:
        - data/windows/${item.test_dataset}.parquet
        - data/trajectories/${item.test_dataset}_splits.json
        - data/trajectories/${item.test_dataset}_rows.parquet
        - data/trajectories/${item.train_dataset}_splits.json
        - data/trajectories/${item.train_dataset}_rows.parquet
        - data/fields/${item.test_dataset}
        - data/neighbours/${item.test_dataset}
        - data/patches/${item.test_dataset}
        - models/${item.train_benchmark}/${item.train}/env.ckpt
        - models/${item.train_benchmark}/${item.train}/inertial.ckpt
        - models/${item.train_benchmark}/${item.train}/motion.ckpt
        - models/${item.train_benchmark}/${item.train}/speed.ckpt
        - models/${item.train_benchmark}/${item.train}/social.ckpt
        - models/${item.train_benchmark}/${item.train}/finetuned
      params:
        - transfer.methods
        - transfer.pairs.${key}
        - ablation.variants
        - eval
        - sampler
        - windows.${item.test_dataset}
        - windows.${item.train_dataset}
        - fields.${item.train_dataset}.geometry
        - data.${item.test_dataset}
        - model
      metrics:
        - metrics/transfer/${key}.json:
            cache: false
  robustness:
    desc: each fold's networks on its validation files read at other time scales (speeds times the factor, the same paths), every method of robustness.methods on the same targets -> reports/robustness.json, reports/robustness.md
    cmd: python -m pipeline.robustness
    deps:
      - data/trajectories/${robustness.dataset}.parquet
      - data/trajectories/${robustness.dataset}_splits.json
      - data/raw  # the scene images of the copies' patches
      - models/${robustness.benchmark}
    params:
      - robustness
      - evaluations
      - train.held_out_val
      - ablation.variants
      - eval
      - sampler
      - data.${robustness.dataset}
      - windows.${robustness.dataset}
      - fields.${robustness.dataset}
      - patches.${robustness.dataset}
      - model
    metrics:  # in reports/, not metrics/: report and fields_report read the whole metrics/ folder
      - reports/robustness.json:
          cache: false
    outs:
      - reports/robustness.md:
          cache: false
  prediction_figures:
    foreach: ${figures.predictions.examples}
    do:
      desc: a Figure-4/5-style picture of a trained fold's predictions (docs/figures/predictions/<example>.png), the same agent before and after fine-tuning (<example>_finetuning.png) and its learned modes (<example>_modes.png); the dashboard logs them into MLflow
      cmd: python -m pipeline.prediction_figures --example ${key}
      deps:
        - data/fields/${item.dataset}
        - data/neighbours/${item.dataset}
        - data/patches/${item.dataset}
        - models/${item.benchmark}/${item.fold}/env.ckpt
        - models/${item.benchmark}/${item.fold}/inertial.ckpt
        - models/${item.benchmark}/${item.fold}/motion.ckpt
        - models/${item.benchmark}/${item.fold}/speed.ckpt
        - models/${item.benchmark}/${item.fold}/social.ckpt
        - models/${item.benchmark}/${item.fold}/finetuned
      params:
        - figures.predictions.k_samples
        - figures.predictions.seed
        - figures.predictions.examples.${key}
        - fields.${item.dataset}
        - windows.${item.dataset}
        - model
        - sampler
        - samplers
        - calibrated_sampler
      outs:
        - docs/figures/predictions/${key}.png:
            cache: false
        - docs/figures/predictions/${key}_finetuning.png:
            cache: false
        - docs/figures/predictions/${key}_modes.png:
            cache: false
  social_figure:
    desc: what the social force F of a fold's rho does (docs/figures/predictions/social_<fold>.png; the dashboard logs it into MLflow) - a meeting and a following test target with rho's input channels, F and the predictions with and without F, and mean |F| against the distance to the nearest neighbour over the fold's test targets
    cmd: python -m pipeline.social_figure
    deps:
      - data/fields/eth_ucy
      - data/neighbours/eth_ucy
      - data/patches/eth_ucy
      - data/trajectories/eth_ucy_splits.json
      - models/eth_ucy/${figures.social.fold}/env.ckpt
      - models/eth_ucy/${figures.social.fold}/inertial.ckpt
      - models/eth_ucy/${figures.social.fold}/motion.ckpt
      - models/eth_ucy/${figures.social.fold}/speed.ckpt
      - models/eth_ucy/${figures.social.fold}/social.ckpt
      - models/eth_ucy/${figures.social.fold}/finetuned
    params:
      - figures.social
      - fields.eth_ucy
      - windows.eth_ucy
      - model
    outs:
      - docs/figures/predictions/social_${figures.social.fold}.png:
          cache: false
  report:
    desc: per-fold metrics -> paper-style tables (reports/eth_ucy.md, reports/sdd.md) and their JSON
    cmd: python -m pipeline.report
    deps:
      - metrics  # every fold's metrics and every transfer pair's
      - data/trajectories/sdd_raw_splits.json  # the paper fold's videos, which the SDD report counts
    params:
      - eval.k_samples
      - eval.benchmarks
      - eval.datasets
      - eval.collision_radius_m
      - eval.group_collision_radius_m
      - eval.subsets
      - data.sdd_raw.split.test_fraction
      - evaluations
      - sampler
      - calibrated_sampler
      - transfer.pairs
    outs:
      - reports/eth_ucy.md:
          cache: false
      - reports/sdd.md:
          cache: false
      - reports/generic.md:
          cache: false
      - reports/transfer.md:
          cache: false
    metrics:
      - reports/eth_ucy.json:
          cache: false
      - reports/sdd.json:
          cache: false
      - reports/generic.json:
          cache: false
      - reports/transfer.json:
          cache: false
  fields_report:
    desc: every intermediate field of each fold's pf networks measured on its test files against its ground truth or a reference (reports/fields.{json,md}, docs/figures/fields_metrics/*.png), and the numbers as fields/... metrics on the folds' pf runs of MLflow's evaluate experiment
    cmd: python -m pipeline.fields_report
    deps:
      - data/fields
      - data/neighbours
      - data/patches
      - data/raw
      - data/trajectories
      - metrics  # to find each fold's pf run of MLflow (its metrics' hash)
      - models
    params:
      - evaluations
      - eval.batch_size
      - eval.benchmarks
      - data
      - fields
      - patches
      - windows
      - model
      - train.held_out_val
      - figures.social.bin_m
      - figures.social.max_distance_m
      - fields_report
    outs:
      - reports/fields.md:
          cache: false
      - docs/figures/fields_metrics:
          cache: false
    metrics:
      - reports/fields.json:
          cache: false
