# Network sizes (constructor arguments of potential_field.models), one block per network.
env:                               # kappa: scene patch -> environment field (U-Net)
  base_width: 8
  depth: 3
  stem_stride: 2                   # run the U-Net at 32 x 32, upsample the head to 64 x 64
inertial:                          # phi: observed past (agent frame) -> field of the full sample
  hidden: [128]
  start_channels: 32
  n_up: 4
  min_width: 8
motion:                            # zeta_I, zeta_X: field -> unit direction + angle variance; chi: fusion
  zeta:
    base_width: 8
    depth: 3
    stem_stride: 2
  chi:
    hidden: 8
    n_hidden_layers: 2
speed:                             # psi: inertial field -> mean and variance of the speed per future step
  base_width: 8
  depth: 3
  stem_stride: 2
  pooled_size: 4
  hidden: [64]
social:                            # rho: neighbours' field B -> force field F (cells per step)
  base_width: 8
  depth: 3
  stem_stride: 2
