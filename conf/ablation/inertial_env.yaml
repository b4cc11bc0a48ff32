# Evaluation-time switch on the trained networks (no retraining): method pf_inertial_env.
name: inertial_env
method: pf_inertial_env
