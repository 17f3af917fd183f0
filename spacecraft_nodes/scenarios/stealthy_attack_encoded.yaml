# The same perfectly stealthy attack (Lemma 1) against the ENCODED loop (eps = 0.15 from
# 2 s): the injected u_a reaches the plant as u_a / (1 + eps xi), which the attacker's model cannot
# reproduce, so the residual jumps at the injection and the detector latches.
# Expected (spacecraft analyze --json): encoding.residual_jump_decades ~ 14,
# encoding.detection_delay_s = 0.001 (one link period), alarms.encoding_detector [5.001]; the true
# pitch drifts while the deceived estimate stays put (encoding.attack).
# Three-panel figure, encoding off against on:
#   spacecraft compare BAG_UNENCODED BAG_ENCODED --plots DIR   -> encoding_comparison.png
# Report's 40 s version: --set duration_s=80 --set stealthy_attack.start_s=40
name: stealthy_attack_encoded
description: Lemma-1 stealthy attack on pitch at 5 s, encoding on (detected)
duration_s: 10.0
sample_time_s: 0.001
link:
  # 10 ms radio frames, one tick each, so --realtime 1.0 holds (README "Frames"; 1: unframed)
  frame_samples: 10
seed: 1
plant:
  model: linear
  initial_attitude_deg: [5.0, -3.0, 2.0]
noise:
  enabled: false
observer:
  enabled: true
chua:
  enabled: true
encoding:
  enabled: true
  eps: 0.15
  start_s: 2.0
stealthy_attack:
  enabled: true
  start_s: 5.0
  r_a_n_m: 1.0
  target_axis: pitch
encoding_detector:
  enabled: true
