# The defended loop: as sse_rate_gyro_attack (a 1 deg/s bias on the pitch rate gyro, sensor 2,
# from t = 40 s), but the PD controller feeds back the secure estimate x_hat instead of the
# received measurement (controller.state_source: secure_estimate).  The decoder rejects the attacked
# gyro, so the attack neither fools the estimate nor steers the spacecraft: the true attitude stays
# at the origin, where sse_rate_gyro_attack is driven about -16 deg off in pitch.
# Compare: spacecraft run sse_rate_gyro_attack; spacecraft run sse_rate_gyro_attack_defended.
name: sse_rate_gyro_attack_defended
description: as sse_rate_gyro_attack, controller on the secure estimate - the attack is defeated
duration_s: 120.0
sample_time_s: 0.1
seed: 4
plant:
  sensors: six
  initial_attitude_deg: [5.0, -3.0, 2.0]
controller:
  state_source: secure_estimate
noise:
  enabled: true
  gyro_sigma_deg_s: 0.05
  angle_sigma_deg: 0.01
secure_estimator:
  enabled: true
  attacks: 1
sensor_attacks:
  - {type: bias, sensor: 2, start_s: 40.0, bias_deg_s: 1.0}
