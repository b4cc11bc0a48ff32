# Only the fine-tuned 'inertial' model (stage finetune@<fold>; see all.yaml).
name: inertial
variants: [inertial]
