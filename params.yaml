data:
  eth_ucy:
    root: data/raw/eth_ucy
    splits_dir: sgan_splits
    folds:
    - eth
    - hotel
    - univ
    - zara1
    - zara2
    frames_per_step: 10
    seconds_per_step: 0.4
    limits:
      world_bound_m: 10000.0
      max_speed_mps: 15.0
    image: reference.png
    homography: H_img2world_uv.txt
    scenes:
      biwi_eth:
        scene: eth
        view: eth
      biwi_hotel:
        scene: hotel
        view: hotel
      crowds_zara01:
        scene: zara1
        view: zara1
      crowds_zara02:
        scene: zara2
        view: zara2
      crowds_zara03:
        scene: zara3
        view: zara1
      students001:
        scene: univ
        view: univ
      students003:
        scene: univ
        view: univ
      uni_examples:
        scene: uni_examples
        view: univ
    scene_checks:
      min_share_in_image: 0.9
      min_image_px: 32
    regenerate_splits: false
  sdd_trajnet:
    root: data/raw/sdd
    split_dir: trajnet_split
    splits:
    - train
    - test
    ratio_file: H_SDD.txt
    ratio_version: A
    image: raw/{scene}/video{video}/reference.jpg
    frames_per_step: 12
    seconds_per_step: 0.4
    agent_type: Pedestrian
    segment_steps: 20
    limits:
      world_bound_m: 10000.0
      max_speed_mps: 100.0
    scene_checks:
      min_share_in_image: 0.95
      min_image_px: 32
    regenerate_splits: false
  sdd_raw:
    root: data/raw/sdd
    annotations_glob: raw/*/video*/annotations.txt
    scales_file: estimated_scales.yaml
    image: raw/{scene}/video{video}/reference.jpg
    frames_per_step: 12
    seconds_per_step: 0.4
    limits:
      world_bound_m: 10000.0
      max_speed_mps: 50.0
    split:
      test_fraction: 0.2
      val_fraction: 0.15
      seed: 0
    scene_checks:
      min_share_in_image: 0.95
      min_image_px: 32
    regenerate_splits: false
windows:
  eth_ucy:
    protocol: scene
    obs_len: 8
    pred_len: 12
    stride: 1
    min_agents: 2
  sdd_trajnet:
    protocol: segment
    obs_len: 8
    pred_len: 12
  sdd_raw:
    protocol: scene
    obs_len: 8
    pred_len: 10
    stride: 2
    min_agents: 1
    target_types:
    - Pedestrian
fields:
  eth_ucy:
    geometry:
      height_cells: 32
      width_cells: 32
      metres_per_cell: 0.75
      agent_col: 12.0
      agent_row: 16.0
      heading: last_step
      heading_steps: 2
    width_cells: 1.5
    neighbour_radius_m: 5.0
    stopped_speed_mps: 0.2
    chunk_targets: 1024
    workers: 2
  sdd_trajnet:
    geometry:
      height_cells: 32
      width_cells: 32
      metres_per_cell: 0.75
      agent_col: 12.0
      agent_row: 16.0
      heading: last_step
      heading_steps: 2
      world_y: down
    width_cells: 1.5
    neighbour_radius_m: 5.0
    stopped_speed_mps: 0.2
    chunk_targets: 1024
    workers: 2
  sdd_raw:
    geometry:
      height_cells: 32
      width_cells: 32
      metres_per_cell: 0.75
      agent_col: 12.0
      agent_row: 16.0
      heading: last_step
      heading_steps: 2
      world_y: down
    width_cells: 1.5
    neighbour_radius_m: 5.0
    stopped_speed_mps: 0.2
    chunk_targets: 1024
    workers: 2
patches:
  eth_ucy:
    border_value: 0
    chunk_patches: 4096
    environment:
      centre_grid_m: 3.0
      min_points: 10
      max_centres: 32
      rotations: 8
      max_angle_deg: 45.0
      min_net_u_fraction: 0.25
      require_entry_exit: false
      min_inside_points: 2
      max_pieces_per_patch: 4
      seed: 0
  sdd_trajnet:
    border_value: 0
    chunk_patches: 4096
    environment:
      centre_grid_m: 3.0
      min_points: 10
      max_centres: 24
      max_pieces_per_patch: 3
      rotations: 8
      max_angle_deg: 45.0
      min_net_u_fraction: 0.25
      require_entry_exit: false
      min_inside_points: 2
      seed: 0
  sdd_raw:
    border_value: 0
    chunk_patches: 4096
    environment:
      centre_grid_m: 3.0
      min_points: 10
      max_centres: 24
      max_pieces_per_patch: 3
      rotations: 8
      max_angle_deg: 45.0
      min_net_u_fraction: 0.25
      require_entry_exit: false
      min_inside_points: 2
      seed: 0
figures:
  fields:
    a_environment_zara:
      kind: environment
      dataset: eth_ucy
      source_file: crowds_zara01_train.txt
    b_inertial_zara:
      kind: inertial
      dataset: eth_ucy
      source_file: crowds_zara01.txt
    b_inertial_eth:
      kind: inertial
      dataset: eth_ucy
      source_file: biwi_eth.txt
    b_inertial_sdd:
      kind: inertial
      dataset: sdd_trajnet
      source_file: test/quad_0.txt
    c_neighbours_univ:
      kind: social
      dataset: eth_ucy
      source_file: students003.txt
  predictions:
    k_samples: 20
    seed: 0
    examples:
      zara1_long:
        kind: long
        fold: zara1
        source_file: crowds_zara01.txt
        benchmark: eth_ucy
        dataset: eth_ucy
      eth_turn:
        kind: turn
        fold: eth
        source_file: biwi_eth.txt
        benchmark: eth_ucy
        dataset: eth_ucy
      hotel_long:
        kind: long
        fold: hotel
        source_file: biwi_hotel.txt
        benchmark: eth_ucy
        dataset: eth_ucy
      univ_social:
        kind: social
        fold: univ
        source_file: students003.txt
        benchmark: eth_ucy
        dataset: eth_ucy
      trajnet_long:
        kind: long
        fold: trajnet
        source_file: test/hyang_1.txt
        benchmark: sdd
        dataset: sdd_trajnet
  social:
    fold: zara1
    model: full
    max_targets: null
    bin_m: 0.25
    max_distance_m: 5.0
fields_report:
  walking_step_m: 0.1
robustness:
  benchmark: eth_ucy
  dataset: eth_ucy
  folds:
  - eth
  - hotel
  - univ
  - zara1
  - zara2
  time_scales:
  - 0.6
  - 1.0
  - 1.67
  methods:
  - cvm
  - linear
  - pf
  every_nth_window: 1
eval:
  methods:
  - linear
  - cvm
  - cvm_s
  - pf
  - pf_stagewise
  - pf_inertial
  - pf_no_social
  - pf_switch_inertial
  - pf_switch_no_social
  k_samples: 20
  cvm_s:
    heading_sigma_deg: 25.0
  collision_radius_m: 0.2
  group_collision_radius_m: 0.5
  subsets:
    near_radius_m: 2.0
    approach_min_distance_m: 1.0
    closing_speed_mps: 0.2
    approach_radius_m: 1.0
  coverage_horizons_s:
  - 1.2
  - 2.4
  - 4.8
  batch_size: 256
  seed: 0
  benchmarks:
    eth_ucy:
      split: test
      coordinates: xy
      unit: m
    sdd:
      split: test
      coordinates: uv
      unit: px
    generic:
      split: test
      coordinates: xy
      unit: m
  datasets:
    sdd_raw:
      pixel_scale: 0.2
      horizons_s:
      - 1.0
      - 2.0
      - 3.0
      - 4.0
predict:
  max_k: 50
  max_agents: 10000
transfer:
  methods:
  - linear
  - cvm
  - cvm_s
  - pf
  - pf_inertial
  pairs:
    eth-to-paper:
      train: eth
      test: paper
      train_benchmark: eth_ucy
      train_dataset: eth_ucy
      test_benchmark: sdd
      test_dataset: sdd_raw
    trajnet-to-eth:
      train: trajnet
      test: eth
      train_benchmark: sdd
      train_dataset: sdd_trajnet
      test_benchmark: eth_ucy
      test_dataset: eth_ucy
    trajnet-to-hotel:
      train: trajnet
      test: hotel
      train_benchmark: sdd
      train_dataset: sdd_trajnet
      test_benchmark: eth_ucy
      test_dataset: eth_ucy
    trajnet-to-univ:
      train: trajnet
      test: univ
      train_benchmark: sdd
      train_dataset: sdd_trajnet
      test_benchmark: eth_ucy
      test_dataset: eth_ucy
    trajnet-to-zara1:
      train: trajnet
      test: zara1
      train_benchmark: sdd
      train_dataset: sdd_trajnet
      test_benchmark: eth_ucy
      test_dataset: eth_ucy
    trajnet-to-zara2:
      train: trajnet
      test: zara2
      train_benchmark: sdd
      train_dataset: sdd_trajnet
      test_benchmark: eth_ucy
      test_dataset: eth_ucy
model:
  env:
    base_width: 8
    depth: 3
    stem_stride: 2
  inertial:
    hidden:
    - 128
    start_channels: 32
    n_up: 4
    min_width: 8
  motion:
    zeta:
      base_width: 8
      depth: 3
      stem_stride: 2
    chi:
      hidden: 8
      n_hidden_layers: 2
  speed:
    base_width: 8
    depth: 3
    stem_stride: 2
    pooled_size: 2
    hidden:
    - 64
    relative_to_last_speed: true
    base_speed_steps: 2
    features: []
  social:
    inputs:
    - field
    - mask
    - velocity
    - occupancy
    - own_velocity
    future_steps:
    - 0
    - 3
    - 6
    - 12
    sigma_cells: 1.0
    max_neighbours: 32
    force_groups: 1
    base_width: 8
    depth: 3
    stem_stride: 2
  modes:
    count: 20
    base_width: 8
    depth: 3
    stem_stride: 2
    pooled_size: 2
    hidden:
    - 64
train:
  common:
    seed: 0
    batch_size: 64
    num_workers: 0
    torch_threads: 2
    lr: 0.001
    weight_decay: 0.0
    early_stopping_patience: 2
    monitor: val/loss
    nll_beta: 0.0
    log_every_n_steps: 20
    val_epoch_samples: 1000
    final_candidates: 2
  held_out_val:
    sdd_trajnet:
    - train/bookstore_3.txt
    - train/deathCircle_4.txt
    - train/gates_8.txt
    - train/hyang_9.txt
    - train/nexus_9.txt
  env:
    unvisited_weight: 0.01
    rotation_jitter_deg: 22.5
    piece_target: relative
  inertial:
    unvisited_weight: 0.01
  motion:
    monitor: val/rollout_ade
    rollout_weight: 16.0
  speed:
    monitor: val/rollout_ade
    rollout_weight: 16.0
  social:
    smoothness_weight: 0.1
    monitor: val/rollout_ade
    fit_weight: 1.0
    rollout_weight: 16.0
  finetune:
    lr: 0.001
    monitor: val/ade_fde_m
    k_samples: 20
    k_sample_weight: 0.5
    stagewise_weight: 0.01
    smoothness_weight: 0.1
    modes_weight: 1.0
  budget:
    env:
      max_epochs: 8
      train_samples_per_epoch: 6144
      val_samples: 8000
      early_stopping_patience: 3
    inertial:
      max_epochs: 8
      train_samples_per_epoch: 8192
      val_samples: 8000
      early_stopping_patience: 3
    motion:
      max_epochs: 6
      train_samples_per_epoch: 4096
      val_samples: 8000
      early_stopping_patience: 3
    speed:
      max_epochs: 8
      train_samples_per_epoch: 8192
      val_samples: 8000
      early_stopping_patience: 3
    social:
      max_epochs: 4
      train_samples_per_epoch: 4096
      val_samples: 8000
    finetune:
      max_epochs: 5
      train_samples_per_epoch: 3072
      val_samples: 8000
trainer:
  accelerator: cpu
  devices: 1
  num_nodes: 1
  strategy: auto
  precision: 32-true
  deterministic: true
ablation:
  name: all
  variants:
  - full
  - inertial
  - no_social
sampler:
  name: modes
  social_force: true
  spread: 0.0
samplers:
  iid:
    name: iid
    social_force: true
  qmc:
    name: qmc
    social_force: true
    temperature: 1.0
  qmc_narrow:
    name: qmc
    social_force: true
    temperature: 0.85
  mixture:
    name: mixture
    social_force: true
    component_share: 0.5
    heading_correlation: 0.9
  endpoint:
    name: endpoint
    social_force: true
    candidates: 100
    iterations: 10
    representative: mean
    temperature: 1.0
    turn_scale: 0.0
    accel_scale: 0.0
  modes:
    name: modes
    social_force: true
    spread: 0.0
seeds:
  training:
  - 1
  - 2
  benchmark: eth_ucy
  dataset: eth_ucy
  folds:
  - eth
  - hotel
  - univ
  - zara1
  - zara2
  methods:
  - cvm
  - cvm_s
  - pf
  - pf_inertial
  - pf_no_social
  compare:
  - - pf
    - cvm
  - - pf
    - pf_no_social
  - - pf
    - pf_inertial
  - - pf_no_social
    - cvm
profile_name: default
evaluations:
  eth:
    benchmark: eth_ucy
    dataset: eth_ucy
  hotel:
    benchmark: eth_ucy
    dataset: eth_ucy
  univ:
    benchmark: eth_ucy
    dataset: eth_ucy
  zara1:
    benchmark: eth_ucy
    dataset: eth_ucy
  zara2:
    benchmark: eth_ucy
    dataset: eth_ucy
  trajnet:
    benchmark: sdd
    dataset: sdd_trajnet
  paper:
    benchmark: sdd
    dataset: sdd_raw
datasets:
- eth_ucy
- sdd_trajnet
- sdd_raw
calibrated_sampler: iid
