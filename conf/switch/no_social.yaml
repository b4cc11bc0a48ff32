# Evaluation-time switch on the evaluated (fine-tuned full) model, no retraining: F = 0.
name: no_social
method: pf_switch_no_social
