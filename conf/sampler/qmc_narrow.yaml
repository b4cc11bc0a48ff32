# qmc at a temperature below 1: the best-of-K sampler chosen on the validation files before the learned modes (docs/experiments.md); compared as pf:qmc_narrow.
name: qmc
social_force: true               # F drives the samples
temperature: 0.85                # both noises times this: a narrower spread than the model's
