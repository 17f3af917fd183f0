# Secure state estimation, nine sensors: a 5 deg bias on the summation sensor y7 = phi + theta
# (sensor 7, sum_phi_theta) from t = 40 s.  The added sensors are as protected as the original
# ones: the subset without sensor 7 is observable and clean, the attack is rejected and x_hat stays
# on the true state.  Expected (spacecraft analyze --json): decoded_correct_fraction ~1,
# state_error_rms at the noise level, attack_tracking_ratio ~0.
# The PD controller acts on the received (attacked) measurement, not on x_hat, so the attack still
# steers the spacecraft off its reference; the secure estimate shows where it really points.
name: sse9_summation_attack
description: nine sensors, +5 deg bias on the phi+theta summation sensor at 40 s - rejected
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
  - {type: bias, sensor: 7, start_s: 40.0, bias_deg: 5.0}
