# One GPU. cuDNN kernels are not bitwise deterministic; set deterministic: true to trade speed for it.
accelerator: gpu
devices: 1
num_nodes: 1
strategy: auto
precision: 32-true
deterministic: false
