# Training (stage `train_<net>@<fold>`). Sample budgets come from the profile (conf/profile).
common:
  seed: 0
  batch_size: 64
  num_workers: 0
  torch_threads: 2
  lr: 1.0e-3
  weight_decay: 0.0
  early_stopping_patience: 2       # epochs without a better val loss
  log_every_n_steps: 20
held_out_val:                      # datasets without val files: training videos held out for model selection
  sdd_trajnet: [train/bookstore_3.txt, train/deathCircle_4.txt, train/gates_8.txt, train/hyang_9.txt, train/nexus_9.txt]
env:
  unvisited_weight: 0.01           # lambda on cells no trajectory visits
  rotation_jitter_deg: 22.5        # random patch rotation in training (test patches are not multiples of 45 degrees)
inertial:
  unvisited_weight: 0.01
motion: {}
speed: {}
social:
  smoothness_weight: 0.1
