# iid's distribution drawn with scrambled Sobol points over (heading, speed) noise, shifted per agent.
name: qmc
