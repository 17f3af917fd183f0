# Fault diagnosis: a single angle-sensor fault, a +0.5 deg bias on the roll angle sensor
# (sensor 4, angle_phi) from t = 40 s; gyro noise 0.05 deg/s, angle noise 0.01 deg, attitude hold,
# ideal link.  The remaining roll gyro cannot observe the angle, so the nominal observer
# dead-reckons it from the known initial state (uio.known_initial_state, the plant's initial
# state) and the gyro.  Expected (spacecraft analyze --json, fault_diagnosis):
# channels.angle_phi.reconstruction_delay_samples <= 2, reconstruction_rmse ~0.01 deg (the noise
# floor, within 10 %), isolated true, alarmed_channels [angle_phi], false_alarms 0.
name: uio_angle_sensor_bias
description: +0.5 deg bias on the roll angle sensor at 40 s - reconstructed at the noise floor, isolated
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
  - {type: bias, sensor: angle_phi, start_s: 40.0, bias_deg: 0.5}
uio:
  enabled: true
detector:
  enabled: true
