# Evaluation-time switch on the trained networks (no retraining): method pf.
name: full
method: pf
