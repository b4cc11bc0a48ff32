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
