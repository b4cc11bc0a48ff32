# Only the fine-tuned 'full' model (stage finetune@<fold>; see all.yaml).
name: full
variants: [full]
