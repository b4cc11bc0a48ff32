# The fine-tuned models (stage finetune@<fold>) to train: each variant is a model of its own.
# `dvc exp run --queue -S ablation=inertial,no_social,full` trains and reports one per experiment.
name: all
variants: [full, inertial, no_social]
