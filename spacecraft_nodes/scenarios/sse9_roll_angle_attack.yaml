# Secure state estimation, nine sensors (the six plus the summation sensors y7 = phi + theta,
# y8 = theta + psi, y9 = phi + psi): the same 5 deg roll-angle bias as sse_roll_angle_attack
# (sensor 4, from t = 40 s).  Every 7-sensor subset is observable (Theorem 1 holds), so the
# subset without sensor 4 is a clean hypothesis: the attack is rejected and x_hat stays on the
# true state.  Expected (spacecraft analyze --json): decoded_correct_fraction ~1, state_error_rms
# at the noise level, attack_tracking_ratio ~0.  `--plots` draws the success figure.
# The PD controller acts on the received (attacked) measurement, not on x_hat, so the attack still
# steers the spacecraft off its reference; the secure estimate shows where it really points.
name: sse9_roll_angle_attack
description: nine sensors, +5 deg bias on the roll-angle sensor at 40 s - rejected
duration_s: 120.0
sample_time_s: 0.1
seed: 4
plant:
  sensors: nine
  initial_attitude_deg: [5.0, -3.0, 2.0]
noise:
  enabled: true
  gyro_sigma_deg_s: 0.05
  angle_sigma_deg: 0.01
secure_estimator:
  enabled: true
  attacks: 1
sensor_attacks:
  - {type: bias, sensor: angle_phi, start_s: 40.0, bias_deg: 5.0}
