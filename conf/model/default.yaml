# Network sizes (constructor arguments of potential_field.models), one block per network.
env:                               # kappa: scene patch -> environment field (U-Net)
  base_width: 8
  depth: 3
  stem_stride: 2                   # run the U-Net at 16 x 16, upsample the head to the 32 x 32 grid
                                   # input_norm (optional, default none): instance standardises each patch's channels
                                   # first (+model.env.input_norm=instance). Tried for unseen cameras, not adopted: better
                                   # single predictions from SDD to ETH/UCY, much worse from ETH/UCY to SDD (docs/experiments.md)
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
  pooled_size: 2                   # the deepest map's side: 32 / (stem_stride 2 * 2**depth 3) = 2 (a larger pool only copies)
  hidden: [64]
  relative_to_last_speed: true     # mean = softplus(raw + softplus^-1(base speed)): raw 0 keeps that speed
  base_speed_steps: 2              # base speed: length of the least-squares velocity over the last k positions (2 = the last step)
  features: []                     # observed feature families into the head (fields.observed: step_speeds, speed_changes, stopped,
                                   # neighbours, nearest_ahead, scene_speed). Not adopted: on the val files all six gave a worse
                                   # no-social single prediction (zara1 0.441/0.958 -> 0.446/0.978 m, eth 0.433/0.939 -> 0.434/0.938),
                                   # step_speeds alone 0.445/0.971 on zara1, and a tie after fine-tuning (zara1 0.431/0.924 either way)
social:                            # rho: channels drawn from the neighbours' observed states -> force field F (cells per step)
  inputs: [field, mask, velocity, occupancy, own_velocity]  # B, its mask, neighbours' velocities, their constant-velocity
                                   # occupancy at future_steps, the target's own velocity (models.social.SOCIAL_INPUTS)
  future_steps: [0, 3, 6, 12]      # occupancy channels: neighbours at their last observed position and +1.2, +2.4, +4.8 s
  sigma_cells: 1.0                 # Gaussian splat of a neighbour (cells; 0.75 m)
  max_neighbours: 32               # nearest neighbours within r stored per target (stage neighbours; 99 % of ETH/UCY targets have <= 35)
  force_groups: 1                  # force maps over the predicted steps (1: one static force; T: one per step)
  base_width: 8
  depth: 3
  stem_stride: 2
modes:                             # mu: learned modes of the future, trained by fine-tuning winner-takes-all (models.modes)
  count: 20                        # M modes per agent; 0: none (the sampler `modes` needs M > 0 dividing eval.k_samples)
  base_width: 8
  depth: 3
  stem_stride: 2
  pooled_size: 2
  hidden: [64]
