# Secure state estimation on the node graph, over seeds: the pitch-gyro bias of
# sse_rate_gyro_attack at two magnitudes, three noise seeds each (the figures show the mean over
# the seeds with its 95 % confidence band).  The deterministic sweeps are sse_bias_rates/_angles.
name: sse_bias
description: pitch-gyro bias on the node graph, two magnitudes, three seeds
base: sse_rate_gyro_attack
runner: in-process
seeds: [1, 2, 3]
vary:
  grid:
    sensor_attacks.0.bias_deg_s: [0.05, 1.0]
metrics: [secure_estimation.decoded_correct_fraction, secure_estimation.isolation_delay_s, secure_estimation.state_error_rms.angles_deg]
retention: {bags: thin}
