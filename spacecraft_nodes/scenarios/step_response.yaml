# Closed-loop step response: a 10-degree step in the attitude reference on every axis at t = 0,
# sensor noise off, ideal link.  Expected (spacecraft analyze --json): overshoot ~1.5 % and
# +/-2 % settling ~37.5 s on all three axes (omega_n = 0.1 rad/s, zeta = 0.8).
name: step_response
description: 10 deg attitude step on each axis, noise off, ideal link
duration_s: 100.0
sample_time_s: 0.1
seed: 1
plant:
  model: linear
  inertia_kg_m2: [10.0, 12.0, 2.0]
  sensors: six
controller:
  natural_frequency_rad_s: 0.1
  damping_ratio: 0.8
noise:
  enabled: false
link:
  uplink: {delay_ticks: 0, drop_probability: 0.0}
  downlink: {delay_ticks: 0, drop_probability: 0.0}
events:
  - {type: reference, t_s: 0.0, attitude_deg: [10.0, 10.0, 10.0]}
