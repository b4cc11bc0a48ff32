# Evaluation (stages `evaluate`, `report`).
methods: [linear, cvm, cvm_s]
k_samples: 20                      # best-of-K for minADE_K / minFDE_K
cvm_s:
  heading_sigma_deg: 25.0          # CVM-S (Schoeller et al. 2020): heading rotated by N(0, sigma) per sample
seed: 0
benchmarks:
  eth_ucy:
    split: test                    # the held-out scene's files
    coordinates: xy                # meters
    unit: m
  sdd:
    split: test
    coordinates: uv                # pixels of the full-resolution reference image
    unit: px
