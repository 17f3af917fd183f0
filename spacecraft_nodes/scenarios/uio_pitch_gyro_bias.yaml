# Fault diagnosis, Scenario 1: a +0.3 deg/s bias on the pitch rate gyro (sensor 2,
# gyro_q) from t = 40 s, gyro noise sigma = 0.05 deg/s (angle sensors 0.01 deg), attitude hold at
# zero, ideal link.  The PD controller feeds the biased rate back, so the craft really rotates
# (about -16 x 0.3 = -4.8 deg in pitch); the UIO, which uses the torque the plant held, follows
# that motion and isolates the gyro.  Expected (spacecraft analyze --json, fault_diagnosis):
# channels.gyro_q.reconstruction_delay_samples <= 2, reconstruction_rmse ~0.05 deg/s (the noise
# floor, rmse_over_noise_sigma within 1 +/- 0.1), isolated true, alarmed_channels [gyro_q],
# false_alarms 0.  spacecraft analyze --plots DIR writes fault_reconstruction_gyro_q.png
# (measured vs estimated pitch rate; a_hat vs the true bias).
name: uio_pitch_gyro_bias
description: +0.3 deg/s bias on the pitch gyro at 40 s - UIO locks on it, gyro_q isolated
duration_s: 120.0
sample_time_s: 0.1
seed: 3
plant:
  sensors: six
noise:
  enabled: true
  gyro_sigma_deg_s: 0.05
  angle_sigma_deg: 0.01
faults:
  - {type: bias, sensor: 2, start_s: 40.0, bias_deg_s: 0.3}
uio:
  enabled: true
detector:
  enabled: true
  k_sigma: 4.0
  confirm_samples: 2
  clear_hold_s: 2.0
