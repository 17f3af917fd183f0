# Encoding depth eps: the Lemma-1 attack (1 N m on pitch, 0.5 s after the detector arms) against
# the encoded loop, one eps per run, on the layer's numpy loop (the graph reproduces it sample for
# sample).  Peak residual grows linearly with eps; the detection delay falls to one link period.
name: epsilon
description: Lemma-1 attack against the encoded loop over the encoding depth eps
base: encoding.epsilon
runner: core
seeds: [0]
vary:
  grid:
    eps: [1.0e-09, 1.0e-08, 1.0e-07, 1.0e-06, 1.0e-05, 0.0001, 0.001, 0.01, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4]
metrics: [peak_residual, detection_delay_s, residual_jump_decades, encoder_guard_count, decoder_guard_count, within_guard,
  fast, mu]
retention: {bags: drop}
