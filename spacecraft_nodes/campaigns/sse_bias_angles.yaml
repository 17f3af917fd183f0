# Secure state estimation, deterministic (noise-free) bias sweep on angle channels: roll angle
# on the six, nine and compact suites and the nine-sensor summation sensor sum_phi_theta.
name: sse_bias_angles
description: noise-free bias sweep on angle channels (six, nine, compact)
base: secure_estimation.sse_bias
runner: core
seeds: [0]
vary:
  grid:
    magnitude: [0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 45.0, 90.0]
  list:
  - {suite: six, channel: angle_phi}
  - {suite: nine, channel: angle_phi}
  - {suite: nine, channel: sum_phi_theta}
  - {suite: compact, channel: lead_phi}
metrics: [sensor, unit, decoded_correct_fraction, decoded_correctly, angle_error_rms_deg, rate_error_rms_deg_s, channel_error_rms,
  predicted_isolable]
retention: {bags: drop}
