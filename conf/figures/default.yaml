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
