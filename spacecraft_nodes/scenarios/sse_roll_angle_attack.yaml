# Secure state estimation, six sensors: a 5 deg bias on the roll-angle sensor (sensor 4,
# angle_phi) from t = 40 s - the failure case.  Every observable 5-sensor subset of the original
# suite contains sensor 4 (spacecraft observability --sensors 6: angle sensors are "blind"), so
# no trusted subset can exclude it: the decoder is fooled and x_hat follows the attack.
# Expected (spacecraft analyze --json): secure_estimation.decoded_correct_fraction = 0,
# attacked_channel_errors[0].attack_tracking_ratio ~1 (x_hat's roll error ~ the 5 deg bias).
# The PD controller acts on the received measurement, so the spacecraft really rolls to -5 deg.
# `spacecraft analyze BAG --plots DIR` draws the failure figure (secure_estimation.png).
name: sse_roll_angle_attack
description: six sensors, +5 deg bias on the roll-angle sensor at 40 s - decoder fooled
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
  - {type: bias, sensor: 4, start_s: 40.0, bias_deg: 5.0}
