# Fault diagnosis: ten fault-free minutes (6001 samples) with the UIO and the detector
# running; gyro noise 0.05 deg/s, angle noise 0.01 deg, a 10 deg attitude slew on every axis at
# t = 20 s, ideal link.  The threshold rule mu_i = 4 sigma_i with 2-sample confirmation predicts
# ~1.4e-4 false alarms in this run (core/detector.py).  Expected (spacecraft analyze --json,
# fault_diagnosis): faulty_channels [], false_alarms 0, alarmed_channels [], and the worst
# fault-free residual (the detector's statistic) below mu: worst_residual_over_mu < 1.
name: uio_fault_free
description: 10 fault-free minutes with a slew - no false alarm
duration_s: 600.0
sample_time_s: 0.1
seed: 3
plant:
  sensors: six
noise:
  enabled: true
  gyro_sigma_deg_s: 0.05
  angle_sigma_deg: 0.01
events:
  - {type: reference, t_s: 20.0, attitude_deg: [10.0, 10.0, 10.0]}
uio:
  enabled: true
detector:
  enabled: true
