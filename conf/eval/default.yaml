# Evaluation (stages `evaluate`, `report`). Every method runs on the same targets of the fold's test files.
methods: [linear, cvm, cvm_s, pf, pf_stagewise, pf_inertial, pf_no_social, pf_switch_inertial, pf_switch_no_social]
k_samples: 20                      # best-of-K for minADE_K / minFDE_K, and the samples of the KDE NLL
cvm_s:
  heading_sigma_deg: 25.0          # CVM-S (Schoeller et al. 2020): heading rotated by N(0, sigma) per sample
collision_radius_m: 0.2            # a predicted target collides when this close to another agent's true position
group_collision_radius_m: 0.5      # the same at a radius for people walking in groups (collision_rate_group)
subsets:                           # interaction subsets (observed data only), each method scored on their targets too
  near_radius_m: 2.0               # near_2m: a neighbour within this distance at the last observed step
  approach_min_distance_m: 1.0     # approaching: a neighbour at least this far away at the last observed step,
  closing_speed_mps: 0.2           #   closing in faster than this, -(r . v_rel) / |r|,
  approach_radius_m: 1.0           #   whose constant-velocity path comes this close within the predicted horizon
coverage_horizons_s: [1.2, 2.4, 4.8]  # calibration: share of truths inside the samples' 50 %/90 % HDRs at these horizons
batch_size: 256                    # targets per batch of the potential-field methods
seed: 0
benchmarks:
  eth_ucy:
    split: test                    # the held-out scene's files
    coordinates: xy                # meters
    unit: m
  sdd:
    split: test
    coordinates: uv                # pixels of the full-resolution reference image
    unit: px
  generic:                         # a dataset of your own (conf/data/<name>.yaml): its test recordings, meters
    split: test
    coordinates: xy
    unit: m
datasets:                          # per dataset: error unit scale and horizons (seconds) of extra ADE/FDE columns
  sdd_raw:                         # the paper's SDD protocol (Table 2, after DESIRE)
    pixel_scale: 0.2               # pixels at 1/5 resolution
    horizons_s: [1.0, 2.0, 3.0, 4.0]
