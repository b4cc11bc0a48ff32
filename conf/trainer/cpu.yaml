# Lightning Trainer arguments: one CPU process (the default).
accelerator: cpu
devices: 1
num_nodes: 1
strategy: auto
precision: 32-true
deterministic: true
