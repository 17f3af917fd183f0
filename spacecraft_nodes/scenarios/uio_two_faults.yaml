# Fault diagnosis: two simultaneous sensor faults from t = 40 s, a +0.3 deg/s bias on
# the yaw rate gyro (sensor 3, gyro_r) and a +0.5 deg bias on the pitch angle sensor (sensor 5,
# angle_theta); gyro noise 0.05 deg/s, angle noise 0.01 deg, attitude hold, ideal link.  Each
# faulty channel is decoupled from the observers once its own alarm is confirmed.  Expected
# (spacecraft analyze --json, fault_diagnosis): for gyro_r and angle_theta
# reconstruction_delay_samples <= 2, reconstruction_rmse at the noise floor (0.05 deg/s, 0.01 deg;
# within 10 %), isolated true; alarmed_channels [gyro_r, angle_theta], false_alarms 0.
name: uio_two_faults
description: yaw gyro +0.3 deg/s and pitch angle sensor +0.5 deg at 40 s - both reconstructed and isolated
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
  - {type: bias, sensor: gyro_r, start_s: 40.0, bias_deg_s: 0.3}
  - {type: bias, sensor: angle_theta, start_s: 40.0, bias_deg: 0.5}
uio:
  enabled: true
detector:
  enabled: true
