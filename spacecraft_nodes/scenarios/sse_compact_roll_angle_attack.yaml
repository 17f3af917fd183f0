# Secure state estimation with the compact six-sensor suite: no sensor is added, but every
# channel mixes rate and angle (lead_i = angle_i + tau rate_i, lag_jk = (angle_j + angle_k) -
# tau (rate_j + rate_k), tau = 0.5 s), which makes every 4-channel subset observable
# (spacecraft observability --sensors compact).  A 5 deg bias on the roll channel (sensor 1,
# lead_phi) from t = 40 s is rejected and x_hat stays on the true state, as with nine sensors.
# Expected (spacecraft analyze --json): decoded_correct_fraction ~1, attack_tracking_ratio ~0.
# (All compact channels are in rad, so their noise is angle_sigma_deg.)
# The PD controller acts on the received (attacked) measurement, not on x_hat, so the attack still
# steers the spacecraft off its reference; the secure estimate shows where it really points.
name: sse_compact_roll_angle_attack
description: compact six-sensor suite, +5 deg bias on the roll channel at 40 s - rejected
duration_s: 120.0
sample_time_s: 0.1
seed: 4
plant:
  sensors: compact
  initial_attitude_deg: [5.0, -3.0, 2.0]
noise:
  enabled: true
  gyro_sigma_deg_s: 0.05
  angle_sigma_deg: 0.01
secure_estimator:
  enabled: true
  attacks: 1
sensor_attacks:
  - {type: bias, sensor: lead_phi, start_s: 40.0, bias_deg: 5.0}
