# Many samples (profile's construction) reduced to K by k-means on their endpoints (the reduction is part of the method).
name: endpoint
social_force: true               # F drives the samples
candidates: 100
iterations: 10
representative: mean
temperature: 1.0
turn_scale: 0.0
accel_scale: 0.0
