# Secure state estimation, deterministic (noise-free) bias sweep on the six-sensor rate gyros:
# the share of post-attack samples the decoder trusts a subset without the attacked sensor.
name: sse_bias_rates
description: noise-free bias sweep on the rate gyros (six sensors)
base: secure_estimation.sse_bias
runner: core
seeds: [0]
vary:
  grid:
    magnitude: [0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0]
  list:
  - {suite: six, channel: gyro_p}
  - {suite: six, channel: gyro_q}
  - {suite: six, channel: gyro_r}
metrics: [sensor, unit, decoded_correct_fraction, decoded_correctly, angle_error_rms_deg, rate_error_rms_deg_s, channel_error_rms,
  predicted_isolable]
retention: {bags: drop}
