# Evaluation-time switch on the trained networks (no retraining): method pf_inertial.
name: inertial
method: pf_inertial
