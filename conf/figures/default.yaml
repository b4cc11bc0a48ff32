# Pictures of the representation (stage `figures` -> docs/figures/fields/<name>.png).
fields:
  a_environment_zara:
    {kind: environment, dataset: eth_ucy, source_file: crowds_zara01_train.txt}
  b_inertial_zara:
    {kind: inertial, dataset: eth_ucy, source_file: crowds_zara01.txt}
  b_inertial_eth:
    {kind: inertial, dataset: eth_ucy, source_file: biwi_eth.txt}
  b_inertial_sdd:
    {kind: inertial, dataset: sdd_trajnet, source_file: test/quad_0.txt}
  c_neighbours_univ:
    {kind: social, dataset: eth_ucy, source_file: students003.txt}
# Predictions of the trained networks (stage `prediction_figures` -> docs/figures/predictions/<name>.png).
# The examples (which fold's networks, which test file) come with the profile (conf/profile/).
predictions:
  k_samples: 20
  seed: 0
# The social force of a fold's trained rho (stage `social_figure` -> docs/figures/predictions/social_<fold>.png):
# a meeting and a following case with rho's inputs, F and the predictions with and without F, and |F|
# against the distance to the nearest neighbour over the fold's test targets.
social:
  fold: zara1                      # an ETH/UCY fold that is trained (a key of evaluations)
  model: full                      # the fine-tuned full model (`pf`), or stagewise (`pf_stagewise`)
  max_targets: null                # null: every test target; else a seeded sample of this many
  bin_m: 0.25                      # distance bins of the curves, meters
  max_distance_m: 5.0              # the curves' last bin ends here, meters
