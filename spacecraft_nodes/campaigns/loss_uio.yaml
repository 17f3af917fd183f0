# Fault detection by the on-board UIO (plant side of the link) as the uplink loses sensor samples: i.i.d. loss at 0.1 .. 0.5, then bursty loss
# (Gilbert-Elliott, loss only in Bad, mean burst of 5 samples) with the same mean rates; the first
# set is the ideal link.  Each point is a full in-process run of the node graph (`spacecraft sweep
# loss` runs this campaign and its twin).
name: loss_uio
description: uplink loss (i.i.d. and bursty) against the on-board UIO
base: uio_pitch_gyro_bias
runner: in-process
seeds: [1]
vary:
  list:
  - {}
  - {link.uplink.drop_probability: 0.1}
  - {link.uplink.drop_probability: 0.2}
  - {link.uplink.drop_probability: 0.3}
  - {link.uplink.drop_probability: 0.5}
  - {link.uplink.drop_probability: 0.0, link.uplink.p_good_to_bad: 0.022222222222222227, link.uplink.p_bad_to_good: 0.2,
    link.uplink.loss_bad: 1.0}
  - {link.uplink.drop_probability: 0.0, link.uplink.p_good_to_bad: 0.05000000000000001, link.uplink.p_bad_to_good: 0.2,
    link.uplink.loss_bad: 1.0}
  - {link.uplink.drop_probability: 0.0, link.uplink.p_good_to_bad: 0.08571428571428572, link.uplink.p_bad_to_good: 0.2,
    link.uplink.loss_bad: 1.0}
  - {link.uplink.drop_probability: 0.0, link.uplink.p_good_to_bad: 0.2, link.uplink.p_bad_to_good: 0.2, link.uplink.loss_bad: 1.0}
metrics: [fault_diagnosis.channels.gyro_q.detection_delay_s, fault_diagnosis.channels.gyro_q.rmse_over_noise_sigma,
  fault_diagnosis.false_alarms, messages./plant/measurement, messages./controller/measurement]
retention: {bags: drop}
