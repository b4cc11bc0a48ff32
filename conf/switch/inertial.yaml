# Evaluation-time switch on the evaluated (fine-tuned full) model, no retraining: O = O_X, F = 0.
name: inertial
method: pf_switch_inertial
