# Cross-dataset (zero-shot) evaluation (stages `transfer@<pair>`, `report` -> reports/transfer.md): a
# trained fold's networks on another dataset's test targets, beside the baselines on the same targets.
# The pairs come with the profile (conf/profile/); each needs the same patch geometry and obs_len on
# both sides, and networks that predict at least the test's pred_len (the first steps are scored).
methods: [linear, cvm, cvm_s, pf, pf_inertial]   # pf_inertial: no environment network (the first suspect on an unseen camera)
pairs: {}
