"""Lightning training on the stored field tensors: the five networks stage-wise (stage ``train``), then
end to end through the rollout (stage ``finetune``); both again under other training seeds (``seeded``,
the seeds pipeline)."""
