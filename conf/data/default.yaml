# Raw data readers (stage `ingest`). Paths are relative to the repository root.
eth_ucy:
  root: data/raw/eth_ucy
  splits_dir: sgan_splits          # Social-GAN leave-one-out split files: <fold>/{train,val,test}/*.txt
  folds: [eth, hotel, univ, zara1, zara2]
  frames_per_step: 10              # SGAN files sample every 10 video frames
  seconds_per_step: 0.4            # nominal; the ETH file is really 0.667 s/step (data/raw/README.md), used as is
  limits:                          # |x|, |y| and step speed beyond these stop ingest and predict (RELIABILITY.md)
    world_bound_m: 10000.0
    max_speed_mps: 15.0            # pedestrians; the real files' fastest step is 6.5 m/s
  image: reference.png
  homography: H_img2world_uv.txt   # [x, y, 1] ~ H [u, v, 1]
  scenes:                          # split-file name prefix -> benchmark scene and camera view folder
    biwi_eth: {scene: eth, view: eth}
    biwi_hotel: {scene: hotel, view: hotel}
    crowds_zara01: {scene: zara1, view: zara1}
    crowds_zara02: {scene: zara2, view: zara2}
    crowds_zara03: {scene: zara3, view: zara1}       # same Zara view, zara1's image
    students001: {scene: univ, view: univ}           # filmed from the students003 viewpoint
    students003: {scene: univ, view: univ}
    uni_examples: {scene: uni_examples, view: univ}
  scene_checks:                    # geometry that cannot be right stops ingest and predict (RELIABILITY.md)
    min_share_in_image: 0.9        # of each file's points inside its image through inv(H); real files 97.5-100 %
    min_image_px: 32               # each image side >= the 32-cell patch side (fields geometry): a pixel per cell
  regenerate_splits: false         # true: ingest may rewrite a committed _splits.json that would change
sdd_trajnet:
  root: data/raw/sdd
  split_dir: trajnet_split         # {train,test}/<scene>_<N>.txt, frame id x y, meters = px * Ratio
  splits: [train, test]
  ratio_file: H_SDD.txt
  ratio_version: A
  image: raw/{scene}/video{video}/reference.jpg
  frames_per_step: 12              # 30 fps video, every 12th frame = 0.4 s
  seconds_per_step: 0.4
  agent_type: Pedestrian
  segment_steps: 20                # every TrajNet id is one 8 + 12 step segment
  limits:
    world_bound_m: 10000.0
    max_speed_mps: 100.0           # real files: 76.1 m/s (an id jumping 30 m in gates_3.txt), then 50.5 and 37.0
  scene_checks:
    min_share_in_image: 0.95       # pixels = meters / Ratio inside the video's image; real files 99.9-100 %
    min_image_px: 32
  regenerate_splits: false
sdd_raw:
  root: data/raw/sdd
  annotations_glob: raw/*/video*/annotations.txt
  scales_file: estimated_scales.yaml  # meters per pixel; equals H_SDD Ratio A where that exists
  image: raw/{scene}/video{video}/reference.jpg
  frames_per_step: 12              # keep every 12th frame of the 30 fps boxes (0.4 s)
  seconds_per_step: 0.4
  limits:                          # bound: on every box corner; speed: between the rows kept (0.4 s)
    world_bound_m: 10000.0
    max_speed_mps: 50.0            # bikers, carts and cars too; the real files' fastest step is a biker's 32.5 m/s
  split:                           # the paper's protocol: random 4:1 train/test split by video
    test_fraction: 0.2
    val_fraction: 0.15             # of the training videos, held out for model selection
    seed: 0
  scene_checks:
    min_share_in_image: 0.95       # box centres inside the video's image; real files 100 %
    min_image_px: 32
  regenerate_splits: false         # the seeded video split decides the test set: a change must be asked for
