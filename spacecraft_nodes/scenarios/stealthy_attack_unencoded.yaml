# The perfectly stealthy attack (Lemma 1) against the classical loop: from 5 s the
# network injects u_a = -K x_a + r_a (1 N m on pitch) on the torque and y_a = -C x_a on the
# measurement, so the controller's residual ||y - C x_hat|| does not move.  Encoding off.
# Expected (spacecraft analyze --json): encoding.detection_delay_s null, alarms.encoding_detector
# [], encoding.residual_jump_decades ~ 0 (residual stays at its floor) while the true pitch is
# driven off (encoding.attack.true_angle_change_deg large, estimate_change_deg small).
# Compare with stealthy_attack_encoded: spacecraft compare BAG_THIS BAG_ENCODED --plots DIR.
# Report's 40 s version: --set duration_s=80 --set stealthy_attack.start_s=40
name: stealthy_attack_unencoded
description: Lemma-1 stealthy attack on pitch at 5 s, encoding off (invisible)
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
  enabled: false
stealthy_attack:
  enabled: true
  start_s: 5.0
  r_a_n_m: 1.0
  target_axis: pitch
encoding_detector:
  enabled: true
