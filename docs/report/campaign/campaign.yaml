name: report
description: Scenario 1 of the source report (pitch-gyro bias) as the node graph over
  seeds
base: uio_pitch_gyro_bias
runner: in-process
seeds:
  first: 1
  count: 10
seed: 0
vary:
  grid: {}
  list: []
  random: null
metrics:
- fault_diagnosis.channels.gyro_q.reconstruction_delay_samples
- fault_diagnosis.channels.gyro_q.reconstruction_rmse
- fault_diagnosis.channels.gyro_q.rmse_over_noise_sigma
- fault_diagnosis.channels.gyro_q.detection_delay_s
- fault_diagnosis.channels.gyro_q.isolated
- fault_diagnosis.false_alarms
retention:
  bags: drop
run_timeout_s: 3600.0
