# A 3 s step response with noise on: the smallest graph run a campaign test can afford.
name: short_step
description: 3 s, 10 deg step on each axis, noise on
duration_s: 3.0
sample_time_s: 0.1
seed: 1
noise: {enabled: true}
events:
  - {type: reference, t_s: 0.0, attitude_deg: [10.0, 10.0, 10.0]}
