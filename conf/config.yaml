# Single source of configuration. `dvc exp run` composes this into params.yaml (never edit that file);
# stage scripts read params.yaml. Swap a group with one token, e.g. `dvc exp run -S eval=default`.
defaults:
  - data: [default]               # the built-in datasets; add yours: [default, <name>] (conf/data/<name>.yaml)
  - windows: default
  - fields: default
  - patches: default
  - figures: default
  - fields_report: default
  - robustness: default
  - eval: default
  - predict: default
  - transfer: default
  - model: default
  - train: default
  - trainer: cpu
  - ablation: all
  - sampler: modes                 # the headline best-of-K sampler, of every potential-field method (one token: -S sampler=iid)
  - sampler@samplers.iid: iid      # every sampler evaluated side by side (pf:<name>)
  - sampler@samplers.qmc: qmc
  - sampler@samplers.qmc_narrow: qmc_narrow
  - sampler@samplers.mixture: mixture
  - sampler@samplers.endpoint: endpoint
  - sampler@samplers.modes: modes
  - seeds: default
  - profile: default
  - _self_

# Every configured dataset (the keys of data): the per-dataset stages ingest ... patches run once each.
# A dataset of your own is one more file conf/data/<name>.yaml, chosen with the built-in ones:
# `dvc exp run -S 'data=[default,<name>]'` (docs/your_own_data.md).
datasets: ${oc.dict.keys:data}


# The sampler of `samplers` chosen for calibration (coverage_50/coverage_90 nearest 0.50/0.90 on the
# validation files, docs/experiments.md); `sampler` above is the one chosen for best of K.
calibrated_sampler: iid
