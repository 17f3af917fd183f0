# The report campaign (`spacecraft report --graph`): the source report's Scenario 1 -- a +0.3 deg/s
# bias on the pitch gyro at 40 s -- as the in-process node graph over seeds.  The report's other
# numbers come from the layers' numpy loops, which the graph reproduces sample for sample
# (tests/*/test_graph.py); this campaign shows the graph's own figures beside them: lock delay,
# reconstruction RMSE (0.051 deg/s in the source report) and its ratio to the noise floor,
# detection delay and false alarms.
name: report
description: Scenario 1 of the source report (pitch-gyro bias) as the node graph over seeds
base: uio_pitch_gyro_bias
runner: in-process
seeds: {first: 1, count: 10}
metrics:
  - fault_diagnosis.channels.gyro_q.reconstruction_delay_samples
  - fault_diagnosis.channels.gyro_q.reconstruction_rmse
  - fault_diagnosis.channels.gyro_q.rmse_over_noise_sigma
  - fault_diagnosis.channels.gyro_q.detection_delay_s
  - fault_diagnosis.channels.gyro_q.isolated
  - fault_diagnosis.false_alarms
retention: {bags: drop}
