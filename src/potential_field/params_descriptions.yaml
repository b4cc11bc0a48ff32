# The meaning of every key of params.yaml, by schema class and field (src/potential_field/params_schema.py).
# Read only by the docs generator (python -m potential_field.params_docs > docs/configuration.md) and the
# tests, never by a stage: editing a description reruns nothing. A test keeps these equal to the fields.
SceneEntry:
  scene: Benchmark scene the file belongs to.
  view: Camera view folder under `root` (its image and homography).
Limits:
  world_bound_m: 'Largest accepted |x| and |y|, meters (SDD raw: of every box corner).'
  max_speed_mps: Largest accepted speed between two consecutive kept steps, m/s.
SceneChecks:
  min_share_in_image: Share of each file's track points that must map into its scene image.
  min_image_px: Smallest accepted image side, pixels (a pixel per patch cell).
DataBase:
  root: Folder of the raw dataset, relative to the repository root.
  frames_per_step: Video frames between two trajectory steps.
  seconds_per_step: Seconds between two trajectory steps.
  regenerate_splits: 'true: ingest may rewrite a committed `_splits.json` that would change (false: that stops ingest).'
EthUcyData:
  splits_dir: 'Social-GAN leave-one-out split files: `<fold>/{train,val,test}/*.txt`.'
  folds: Leave-one-out folds to ingest (folders of `splits_dir`).
  image: Scene image file name inside each view folder.
  homography: Image-to-world homography file inside each view folder ([x, y, 1] ~ H [u, v, 1]).
  scenes: Split-file name prefix -> benchmark scene and camera view folder.
SddTrajnetData:
  split_dir: 'TrajNet split files `{train,test}/<scene>_<N>.txt`: frame id x y, meters = px * Ratio.'
  splits: Split folders of `split_dir` to read.
  ratio_file: TrajNet's table of meters per pixel of each video.
  ratio_version: Which Ratio column of `ratio_file` to use.
  image: Scene image path under `root`, with `{scene}` and `{video}` placeholders.
  agent_type: Agent type recorded for every TrajNet track.
  segment_steps: Steps of every TrajNet segment (windows' obs_len + pred_len).
VideoSplit:
  test_fraction: Share of the videos held out for testing.
  val_fraction: Share of the remaining training videos held out for model selection.
  seed: Random seed (NumPy and torch take non-negative seeds).
SddRawData:
  annotations_glob: Glob of the annotation files under `root`.
  scales_file: Meters per pixel of each video (equals TrajNet's Ratio A where that exists).
  image: Scene image path under `root`, with `{scene}` and `{video}` placeholders.
GenericData:
  format: '`generic`: read by `potential_field.data.generic` (a key of `data` other than the three built-in datasets).'
Windows:
  protocol: '`scene`: windows slide over each file''s frame grid; `segment`: every track is one window.'
  obs_len: Observed steps (the inertial network needs two for a displacement).
  pred_len: Predicted steps.
  stride: Steps a scene window's start advances (scene protocol only).
  min_agents: Agents present in every step for a scene window to count (scene protocol only).
  target_types: Agent types that can be targets; the others are neighbours only (scene protocol only; all types when absent).
Geometry:
  height_cells: Patch height H, cells.
  width_cells: Patch width W, cells.
  metres_per_cell: Cell side, meters.
  agent_col: Column of the last observed position, cells; below width_cells.
  agent_row: Row of the last observed position, cells; below height_cells.
  heading: 'Which past motion points along +u: the last observed step, last minus first position, or the least-squares velocity over the last heading_steps positions.'
  heading_steps: 'k: the observed positions the least_squares heading fits (2 = the last step; at most windows.<dataset>.obs_len).'
  world_y: 'Direction of the world''s y axis seen from above: up (x right, y up: +90° turns left, ETH/UCY''s meters) or down (image rows: SDD''s pixels x ratio). down mirrors the agent frame''s rows, so that +v is the agent''s left in every dataset.'
Fields:
  width_cells: 'Trajectory width w, cells: cells within w/2 of the polyline are visited.'
  neighbour_radius_m: Neighbours within this distance of the target at the last observed step count, meters.
  stopped_speed_mps: 'Observed feature `stopped`: the last observed step slower than this, m/s (x data.<dataset>.seconds_per_step).'
  chunk_targets: Targets per vectorised chunk (bounds memory; the unit of parallel work).
  workers: 'Labelling processes (1: in-process); the outputs do not depend on it.'
Environment:
  centre_grid_m: 'Candidate patch centres: squares of this side over the walked area, meters.'
  min_points: Trajectory points a square needs to become a candidate centre.
  max_centres: Centres kept per source file, drawn with `seed`.
  rotations: Rotations of each patch, 360 / rotations degrees apart.
  max_angle_deg: A piece's net motion must be within this angle of +u, degrees.
  min_net_u_fraction: '... and cover at least this share of the patch width along +u.'
  require_entry_exit: 'Pieces must enter and leave the patch (false: tracks may start or end inside).'
  min_inside_points: Track points a piece needs inside the patch.
  max_pieces_per_patch: 'Random (seeded) pieces kept per rotated patch: bounds disk use.'
  seed: Random seed (NumPy and torch take non-negative seeds).
Patches:
  border_value: Fill (0-255, every channel) of patch cells outside the scene image.
  chunk_patches: Patches per warp batch (bounds memory).
FieldFigure:
  kind: Which field the picture shows.
  dataset: Dataset (a key of `data`) the source file belongs to.
  source_file: Source file (as in the dataset's split file) the example is drawn from.
PredictionExample:
  kind: 'Which target is drawn: the longest path, the sharpest turn, or the most neighbours (its force: stage `social_figure`).'
  fold: Fold (a key of `evaluations`) whose networks predict.
  source_file: Test file the target is drawn from.
  benchmark: The fold's benchmark (interpolated from `evaluations` in conf/profile/).
  dataset: The fold's dataset (interpolated from `evaluations` in conf/profile/).
Predictions:
  k_samples: Samples drawn per example.
  seed: Random seed (NumPy and torch take non-negative seeds).
  examples: Name -> example; one picture (and DVC stage) each. Comes with the profile.
SocialFigure:
  fold: ETH/UCY fold whose networks and test targets are drawn; its models must be trained (a key of `evaluations`).
  model: The fine-tuned full model (`pf`) or the stage-wise one before fine-tuning (`pf_stagewise`).
  max_targets: 'Test targets through the model: all (null) or a sample of this many drawn with seed 0.'
  bin_m: Width of the distance bins of the |F| curves, meters.
  max_distance_m: Where the curves' last distance bin ends, meters (a multiple of `bin_m`).
Figures:
  fields: Name -> example of the stage `figures` (docs/figures/fields/<name>.png).
CvmS:
  heading_sigma_deg: Sample headings are rotated by N(0, sigma), degrees.
Benchmark:
  split: Split of the fold that is evaluated.
  coordinates: '`xy`: world meters; `uv`: pixels of the full-resolution reference image.'
  unit: Unit name of the reported errors.
EvalDataset:
  pixel_scale: 'Factor on the errors (SDD paper protocol: pixels at 1/5 resolution).'
  horizons_s: Horizons (seconds, within the prediction) of extra ADE/FDE columns.
Subsets:
  near_radius_m: '`near_2m`: a neighbour within this distance of the target at the last observed step, meters.'
  approach_min_distance_m: '`approaching`: the neighbour is at least this far away at the last observed step, meters.'
  closing_speed_mps: '`approaching`: and closes in faster than this, -(r . v_rel) / |r|, meters per second.'
  approach_radius_m: '`approaching`: and its constant-velocity path comes this close to the target''s within the predicted horizon, meters.'
Sampler:
  name: 'The sampler: iid (one heading and one speed draw per sample), qmc (the same from scrambled Sobol points), profile (qmc over four dimensions: heading, speed, a turn rate and a speed tilt), modes (the learned modes of a model with model.modes.count > 0), mixture (a field per sample, AR(1) heading walk), endpoint (k-means reduction of many candidates of the profile construction).'
  component_share: 'mixture: share of samples driven by O_X or O_I (split by chi''s weight Y) instead of the fused O.'
  heading_correlation: 'mixture: rho of the heading noise''s AR(1) walk over the steps (1: one constant angle).'
  social_force: 'Whether the social force F drives the samples (the single prediction is the method''s own).'
  candidates: 'endpoint: samples of the profile construction (its turn_scale and accel_scale) drawn before the reduction to K (at least eval.k_samples).'
  iterations: 'endpoint: Lloyd iterations of the k-means on the endpoints.'
  representative: 'endpoint: a cluster''s path: its member nearest the centre, or its members'' mean path.'
  spread: 'modes: sd of the Sobol noise around each mode, in the profile space''s units (0: each mode K / M times as it is).'
  temperature: 'qmc: factor on the heading and speed noise (1: the model''s distribution; the likelihood and calibration are measured on the samples drawn). endpoint: factor on every noise dimension of the candidates (above 1: a wider spread to reduce from); the likelihood and calibration are measured at 1.'
  turn_scale: 'profile, endpoint: sd of the turn at the last step, in units of the fused field''s angle sd sigma_O (the heading offset grows linearly over the T steps, from the current heading); 0: no turn.'
  accel_scale: 'profile, endpoint: sd of the speed tilt at the ends of the horizon, in units of psi''s speed sd (the speed offset runs linearly from -a to +a, a ~ N(0, accel_scale^2), about the middle step); 0: no tilt.'
Eval:
  methods: Methods to evaluate, each once.
  k_samples: Best-of-K for minADE_K / minFDE_K, and the samples of the KDE NLL.
  collision_radius_m: A predicted target collides when this close to another agent's true position, meters.
  group_collision_radius_m: The same at a second radius, for people walking in groups (`collision_rate_group`), meters.
  coverage_horizons_s: Horizons (seconds) of the calibration shares coverage_50/coverage_90 (truths inside the samples' 50 %/90 % highest-density regions); the unsuffixed keys are the prediction's last step (4.8 s; 4 s on the SDD paper protocol), whatever the horizons.
  batch_size: Targets per batch of the potential-field methods.
  seed: Random seed (NumPy and torch take non-negative seeds).
  benchmarks: Benchmark name (of `evaluations.<fold>.benchmark`) -> how it measures errors.
  datasets: 'Per dataset: error unit scale and horizons (seconds) of extra ADE/FDE columns.'
UNetBlock:
  base_width: Channels of the first level (doubled per level).
  depth: Down-sampling levels.
  stem_stride: '2: run the U-Net at half resolution and upsample the head.'
SocialModel:
  inputs: 'Input channel families: field (B), mask (B''s mask), velocity (neighbours'' last observed velocities), occupancy (their constant-velocity positions at future_steps), own_velocity (the target''s).'
  future_steps: 'Steps ahead of the last observed one at which the occupancy channels draw the neighbours (0: where they are).'
  sigma_cells: Standard deviation of a neighbour's Gaussian splat, cells.
  max_neighbours: Nearest neighbours within r stored per target (stage neighbours).
  force_groups: 'Force maps over the predicted steps: step tau reads map floor(tau * G / T); 1 is one static force. At most windows.<dataset>.pred_len.'
InertialModel:
  hidden: Hidden layer widths of the MLP.
  start_channels: Channels of the MLP's output grid.
  n_up: Doublings to the patch grid; the patch sides must be divisible by 2**n_up.
  min_width: Fewest channels of an up-sampling stage.
Chi:
  hidden: Hidden width.
  n_hidden_layers: Hidden layers.
MotionModel:
  unit_directions: 'Each bilinear read of a direction field (rollout, teacher-forced displacements) is scaled back to unit length, so that cells whose directions disagree do not slow the step; false (the default): the interpolated vector as read.'
ModesModel:
  count: 'M learned modes per agent (points of the profile sampler''s noise space), trained by fine-tuning winner-takes-all; 0: none.'
  pooled_size: Side of the pooled feature layout; at most the deepest map's side (patch / (stem_stride * 2**depth)).
  hidden: Hidden layer widths of the head.
SpeedModel:
  pooled_size: Side of the pooled feature layout; at most the deepest map's side (patch / (stem_stride * 2**depth)).
  hidden: Hidden layer widths of the head.
  relative_to_last_speed: 'mean = softplus(raw + softplus^-1(base speed)): raw 0 keeps that speed.'
  base_speed_steps: 'k: the base speed is the length of the least-squares velocity over the last k observed positions (2 = the last step).'
  features: Observed feature families (fields.observed) concatenated with the pooled features into the head; [] = none.
  zero_head: 'The head''s last layer starts at zero: an untrained psi predicts the base speed (with relative_to_last_speed, constant velocity''s).'
  smoothed_speed_steps: 'For each k, the least-squares speed over the last k observed positions joins the head''s inputs (cells per step), so that psi can learn when to smooth the observed speed; [] (the default): none.'
ZetaModel:
  heading: 'vector: a raw 2-vector normalised per cell; angle: the angle from +u (the observed heading), its 1x1 head zero-initialised, so an untrained zeta is the constant-velocity heading.'
EnvModel:
  input_norm: 'instance: standardise each channel of each patch over its pixels before the U-Net (insensitive to a camera''s brightness and contrast); none: the patch as stored.'
TrainCommon:
  seed: Random seed (NumPy and torch take non-negative seeds).
  batch_size: Samples per training step.
  num_workers: 'DataLoader worker processes (0: in the training process).'
  torch_threads: torch intra-op threads.
  lr: Adam learning rate.
  weight_decay: Adam weight decay.
  early_stopping_patience: Epochs without a better monitored validation number before stopping.
  monitor: What selects the kept checkpoint (and stops early) where a network sets none.
  nll_beta: 'beta-NLL exponent of the direction and speed losses (0: plain NLL).'
  log_every_n_steps: Training steps between logged values.
  direction_min_step_m: 'Future steps shorter than this (meters) are no direction target in the motion and fine-tuning losses (standing jitter); 0: every step with a defined direction.'
  time_scales: 'Time-scale augmentation: every network but κ also trains on the fold''s training files read at each of these factors (samples/time_scaled.py: speeds times the factor, the same paths; never a test file); [] (the default): the stored files only.'
  lr_schedule: 'Learning rate over the run: constant, or cosine (annealed per step from lr to 0 over max_epochs).'
  ema_decay: 'Exponential moving average of the weights (Lightning''s WeightAveraging, updated every step): validation, the kept checkpoint and the exported network use the average; null (the default): the raw weights.'
  val_epoch_samples: 'Validation samples of each epoch (every s-th, as val_samples): the epochs are ranked on this subset, and its final_candidates best checkpoints are scored again on all val_samples, which choose the kept one; null: every epoch on all val_samples.'
  final_candidates: 'With val_epoch_samples: how many of the best epochs on the subset are scored on all val_samples for the final choice.'
  env_dropout: 'Share of the training samples of the motion networks and of fine-tuning whose environment field is swapped for another sample''s of the batch (an environment field as wrong as an unseen scene''s can be, so that χ learns how far to trust O_I); 0 (the default): none.'
FieldTraining:
  unvisited_weight: lambda on cells no trajectory visits.
EnvTraining:
  rotation_jitter_deg: Random patch rotation in training, degrees (test patches are not multiples of 45 degrees).
  piece_target: 'What κ fits on a piece''s visited cells: absolute, Eq. 7''s values (+1 where the piece starts, −1 where it ends); relative, the potential up to its offset and scale (both centred on the piece, the target rescaled to an even ramp''s spread), since only the gradient drives the motion.'
RolloutTraining:
  monitor: What selects the kept checkpoint (and stops early).
  rollout_weight: Weight of the rollout ADE (cells) in the loss.
SocialTraining:
  smoothness_weight: Weight of the force field's smoothness term.
  monitor: What selects the kept checkpoint (and stops early).
  fit_weight: Weight of the teacher-forced residual fit L_F in the loss.
  rollout_weight: Weight of the full single prediction's rollout ADE (cells) in the loss.
FinetuneTraining:
  lr: Adam learning rate (from the stage-wise weights).
  monitor: What selects the kept checkpoint (and stops early).
  k_samples: Samples of the best-of-K term.
  k_sample_weight: Weight of minADE_K (m) next to the single prediction's ADE + FDE (m).
  stagewise_weight: Weight of the stage-wise losses (direction NLLs, speed NLL, force fit) kept as regularisers.
  smoothness_weight: Weight of the force field's smoothness term in the force fit.
  modes_weight: 'Weight of the learned modes'' winner-takes-all loss: per agent the lowest ADE + FDE (m) of its modes rolled out through the detached fields (with model.modes.count > 0).'
Ablation:
  name: Name of the option (conf/ablation/).
  variants: 'Variants: full (every network), inertial (zeta_X and psi: O = O_X, F = 0), no_social (all but rho).'
Budget:
  max_epochs: Epochs.
  train_samples_per_epoch: Training samples drawn per epoch (seeded).
  val_samples: 'Validation samples, at least (or all): every s-th val target in stored order, s = max(1, n // val_samples).'
  early_stopping_patience: 'Epochs without a better monitored validation number before stopping (default: train.common''s).'
Train:
  held_out_val: 'Datasets without val files: training files held out for model selection.'
Trainer:
  accelerator: Device kind.
  devices: Processes (devices) per node.
  num_nodes: Nodes.
  strategy: Lightning strategy.
  precision: Lightning precision.
  deterministic: Deterministic kernels (bitwise reproducible on CPU).
Predict:
  max_k: Largest accepted `--k`, samples per agent (the benchmarks use K = 20).
  max_agents: Most distinct agent ids in the `--tracks` file.
Evaluation:
  benchmark: Benchmark (a key of `eval.benchmarks`) the fold reports under.
  dataset: Dataset (a key of `data`) whose split file defines the fold.
Transfer:
  train: Fold (a key of `evaluations`) whose trained networks predict.
  test: Fold (a key of `evaluations`) whose evaluation split's targets they predict, under its benchmark's protocol.
  train_benchmark: '`evaluations.<train>.benchmark` (where the networks are: models/<benchmark>/<train>).'
  train_dataset: '`evaluations.<train>.dataset` (the networks'' patch geometry and steps).'
  test_benchmark: '`evaluations.<test>.benchmark` (how errors are measured).'
  test_dataset: '`evaluations.<test>.dataset` (whose windows, fields and patches are read).'
TransferEval:
  methods: Methods run on every pair (each once; the headline sampler only).
  pairs: Pair name (`<train>-to-<test>`) -> the two folds; one `transfer@<pair>` each. Comes with the profile.
Seeds:
  training: 'Training seeds the seeds pipeline (`make seeds`, seeds/dvc.yaml) retrains each fold with; train.common.seed, the default pipeline''s run, is the first seed of the spread and not repeated here.'
  benchmark: Benchmark (a key of `eval.benchmarks`) of every fold of `folds`.
  dataset: Dataset (a key of `data`) of every fold of `folds`, whose fields, patches and neighbours the seed runs read.
  folds: Folds (keys of `evaluations`) retrained with every seed; one `train@<seed>-<fold>`, `finetune@<seed>-<fold>` and `evaluate@<seed>-<fold>` each.
  methods: Methods evaluated per seed and summarised as mean ± sd in reports/seeds.md (pf with every sampler of `samplers`).
  compare: Pairs [a, b] of `methods` whose difference a - b is summarised per seed; a win only when one is lower on every seed, else a tie.
Params:
  datasets: 'The keys of `data` (composed: `${oc.dict.keys:data}`): the datasets of the per-dataset stages `ingest` ... `patches`.'
  sampler: 'The headline best-of-K sampler, chosen for minADE/minFDE on the validation files: the samples of every potential-field method (conf/sampler/; `dvc exp run -S sampler=qmc`).'
  samplers: Samplers evaluated side by side on method pf's fields, reported as pf:<name> (and, for iid and qmc, on CVM-S's heading as cvm_s:<name>).
  calibrated_sampler: 'The key of `samplers` chosen for calibration (coverage_50 and coverage_90 nearest 0.50 and 0.90 on the validation files); the reports name its row pf:<key>.'
  profile_name: Name of the profile (conf/profile/) the sample budgets come from.
  evaluations: Fold -> benchmark and dataset; one `train@<fold>`, `finetune@<fold>` and `evaluate@<fold>` each.
Robustness:
  benchmark: Benchmark (a key of `eval.benchmarks`) of every fold of `folds`.
  dataset: Dataset (a key of `data`, windowed by the scene protocol) of every fold of `folds`, whose validation files are read at each time scale.
  folds: Folds (keys of `evaluations`) whose networks (seed 0, `models/`) are checked on their validation files.
  time_scales: 'Factors the validation files are read at (samples/time_scaled.py: each track resampled at the factor''s multiple of its steps, speeds times the factor); 1: the stored files.'
  methods: Methods scored at every factor (pf with the headline sampler only).
  every_nth_window: 'Every n-th window of each file is scored (1: all): a cheaper check.'
FieldsReport:
  walking_step_m: 'The report''s walking steps: future steps at least this long (meters); their angular errors are reported beside those of every step with a defined direction.'
