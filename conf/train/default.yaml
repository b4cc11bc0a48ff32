# Training (stages `train@<fold>`: the five networks, and `finetune@<fold>`). Sample budgets come from the profile (conf/profile).
common:
  seed: 0
  batch_size: 64
  num_workers: 0
  torch_threads: 2
  lr: 1.0e-3
  weight_decay: 0.0
  early_stopping_patience: 2       # epochs without a better monitored validation number
  monitor: val/loss                # what selects the kept checkpoint (and stops early)
  nll_beta: 0.0                    # beta-NLL exponent of the direction and speed losses (0: plain NLL)
  log_every_n_steps: 20
  val_epoch_samples: 1000          # each epoch ranked on every s-th val target; the best final_candidates rescored on all
  final_candidates: 2              # (eth/univ val, 2 seeds: ties the full per-epoch validation, which took 45 % more time on eth)
held_out_val:                      # datasets without val files: training videos held out for model selection
  sdd_trajnet: [train/bookstore_3.txt, train/deathCircle_4.txt, train/gates_8.txt, train/hyang_9.txt, train/nexus_9.txt]
env:
  unvisited_weight: 0.01           # lambda on cells no trajectory visits
  rotation_jitter_deg: 22.5        # random patch rotation in training (test patches are not multiples of 45 degrees)
  piece_target: relative           # each piece's potential up to offset and scale (inner held-out hotel, zara: walkability AUC
                                   # +0.02 to +0.05 on every scene and seed; stage-wise ADE lower on both, fine-tuned a tie)
inertial:
  unvisited_weight: 0.01
motion:
  monitor: val/rollout_ade         # the fused field rolled out at the true speeds: ADE in cells
  rollout_weight: 16.0             # weight of that rollout ADE (cells) in the loss, next to the direction NLLs
                                   # (zara1 val, best val/rollout_ade: 0 -> 1.17, 1 -> 0.84, 4 -> 0.81, 16 -> 0.80)
speed:
  monitor: val/rollout_ade         # along-track ADE of the mean speeds, cells
  rollout_weight: 16.0             # weight of that along-track ADE (cells) in the loss, next to the speed NLL
                                   # (zara1 val, best val/rollout_ade: 0 -> 0.83, 4 -> 0.80, 16 -> 0.79)
social:
  smoothness_weight: 0.1
  monitor: val/rollout_ade         # the full single prediction (fused field, mean speeds, force) rolled out: ADE in cells
  fit_weight: 1.0                  # weight of the teacher-forced residual fit L_F
  rollout_weight: 16.0             # weight of that rollout ADE (cells), as in the motion and speed losses
finetune:                          # stage finetune@<fold>: ζ_I, ζ_X, χ, ψ (and ρ) tuned together through the rollout
  lr: 1.0e-3                       # zara1 val, ADE/FDE m after 4 epochs (stage-wise 0.438/0.949): 3e-4 0.439/0.949 (3 ep), 1e-3 0.439/0.946
  monitor: val/ade_fde_m           # single prediction's ADE + FDE on the val files, meters
  k_samples: 20                    # samples of the best-of-K term
  k_sample_weight: 0.5             # weight of minADE_K (m) next to ADE + FDE (m); zara1 val, 0 -> 0.436/0.939 but minADE/FDE_20 0.270/0.512 (0.5: 0.246/0.457)
  stagewise_weight: 0.01           # weight of the stage-wise losses (direction NLLs, speed NLL, force fit): keeps the fields interpretable
                                   # (zara1 val: 0.1 -> 0.439/0.946, 0.01 -> 0.437/0.940; the stage-wise sum moves from 2.23 to 2.76)
  smoothness_weight: 0.1           # the force fit's smoothness term (as train.social)
  modes_weight: 1.0                # weight of the learned modes' winner-takes-all ADE + FDE (m), with model.modes.count > 0
