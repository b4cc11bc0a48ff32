# iid's distribution drawn with scrambled Sobol points over (heading, speed) noise, shifted per agent.
name: qmc
social_force: true               # F drives the samples
temperature: 1.0                 # both noises times this (1: the model's distribution)
