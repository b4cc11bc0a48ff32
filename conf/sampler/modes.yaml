# The model's M learned modes (model.modes.count, trained winner-takes-all in fine-tuning): sample j is
# mode j mod M. The best-of-K sampler, chosen on the validation files with M = 20 (docs/experiments.md).
name: modes
social_force: true               # F drives the samples
spread: 0.0                      # profile-space noise around each mode: 0, the modes themselves (M = K)
