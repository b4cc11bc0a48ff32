# Only the fine-tuned 'no_social' model (stage finetune@<fold>; see all.yaml).
name: no_social
variants: [no_social]
