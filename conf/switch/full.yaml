# Evaluation-time switch on the evaluated (fine-tuned full) model, no retraining: method pf.
name: full
method: pf
