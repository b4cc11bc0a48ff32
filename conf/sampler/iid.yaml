# One heading and one speed draw per sample, shared over cells and steps (DESIGN A7, the paper's).
name: iid
social_force: true               # F drives the samples
