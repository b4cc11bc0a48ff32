# Each sample draws the field that drives it (O, or O_X / O_I by chi's weight Y); AR(1) heading walk.
name: mixture
social_force: true               # F drives the samples
component_share: 0.5
heading_correlation: 0.9
