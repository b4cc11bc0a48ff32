# iid's distribution drawn with scrambled Sobol points over (heading, speed) noise, shifted per agent.
name: qmc
social_force: true               # F drives the samples
