# Single source of configuration. `dvc exp run` composes this into params.yaml (never edit that file);
# stage scripts read params.yaml. Swap a group with one token, e.g. `dvc exp run -S eval=default`.
defaults:
  - data: default
  - windows: default
  - fields: default
  - patches: default
  - figures: default
  - eval: default
  - predict: default
  - model: default
  - train: default
  - trainer: cpu
  - ablation: all
  - sampler: qmc                   # the headline sampler, of every potential-field method (one token: -S sampler=iid)
  - sampler@samplers.iid: iid      # every sampler evaluated side by side (pf:<name>)
  - sampler@samplers.qmc: qmc
  - sampler@samplers.mixture: mixture
  - sampler@samplers.endpoint: endpoint
  - profile: default
  - _self_

