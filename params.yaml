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
  sdd_raw:
    root: data/raw/sdd
    annotations_glob: raw/*/video*/annotations.txt
    scales_file: estimated_scales.yaml
    image: raw/{scene}/video{video}/reference.jpg
    frames_per_step: 12
    seconds_per_step: 0.4
    split:
      test_fraction: 0.2
      seed: 0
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
fields:
  eth_ucy:
    geometry:
      height_cells: 64
      width_cells: 64
      metres_per_cell: 0.375
      agent_col: 24.0
      agent_row: 32.0
    width_cells: 3.0
    neighbour_radius_m: 5.0
    chunk_targets: 4096
  sdd_trajnet:
    geometry:
      height_cells: 64
      width_cells: 64
      metres_per_cell: 0.375
      agent_col: 24.0
      agent_row: 32.0
    width_cells: 3.0
    neighbour_radius_m: 5.0
    chunk_targets: 4096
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
eval:
  methods:
  - linear
  - cvm
  - cvm_s
  k_samples: 20
  cvm_s:
    heading_sigma_deg: 25.0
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
seed: 0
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
