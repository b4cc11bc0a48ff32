# Evaluation-time switch on the trained networks (no retraining): method pf_no_social.
name: no_social
method: pf_no_social
