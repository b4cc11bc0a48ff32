# qmc over four dimensions: heading and speed offsets, a turn rate and a speed tilt (prediction.samplers).
name: profile
social_force: true               # F drives the samples
turn_scale: 1.0
accel_scale: 1.0
