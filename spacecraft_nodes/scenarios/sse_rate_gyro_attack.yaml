# Secure state estimation, six sensors (three rate gyros, three angle sensors): a 1 deg/s bias
# on the pitch rate gyro (sensor 2, gyro_q) from t = 40 s.  A rate gyro is isolable with the
# original suite (spacecraft observability --sensors 6), so the decoder trusts the subset without
# sensor 2 and the secure estimate stays on the true state.  Expected (spacecraft analyze --json):
# secure_estimation.decoded_correct_fraction ~1, state_error_rms at the noise level, and
# attacked_channels[0].attack_tracking_ratio ~0 (x_hat does not follow the attack).
# The PD controller acts on the received (attacked) measurement, not on x_hat, so the attack still
# steers the spacecraft off its reference; the secure estimate shows where it really points.
name: sse_rate_gyro_attack
description: six sensors, +1 deg/s bias on the pitch gyro at 40 s - isolated, x_hat on the truth
duration_s: 120.0
sample_time_s: 0.1
seed: 4
plant:
  sensors: six
  initial_attitude_deg: [5.0, -3.0, 2.0]
noise:
  enabled: true
  gyro_sigma_deg_s: 0.05
  angle_sigma_deg: 0.01
secure_estimator:
  enabled: true
  attacks: 1
sensor_attacks:
  - {type: bias, sensor: 2, start_s: 40.0, bias_deg_s: 1.0}
