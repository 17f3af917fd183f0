# Attack magnitude r_a: peak pitch deviation from the un-attacked loop, 20 s after the injection,
# encoding on, one r_a per run on the layer's numpy loop.  The loop is linear in u_a, so the
# deviation is proportional to r_a (input-to-state stability).
name: attack_magnitude
description: peak attitude deviation against the attack magnitude r_a
base: encoding.attack_magnitude
runner: core
seeds: [0]
vary:
  grid:
    r_a_n_m: [0.25, 0.5, 1.0, 2.0, 4.0]
metrics: [peak_attitude_deviation_deg, peak_attitude_deviation_rad, peak_estimate_deviation_rad, detection_delay_s]
retention: {bags: drop}
