# Lightning DDP: `devices` processes per node on `num_nodes` nodes (launch with torchrun or SLURM
# beyond one machine). Each process sees batch_size samples per step.
accelerator: auto                  # cpu processes (gloo) without GPUs
devices: 2
num_nodes: 1
strategy: ddp
precision: 32-true
deterministic: true
