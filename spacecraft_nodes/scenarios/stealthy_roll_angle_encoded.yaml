# The roll-angle attack class that fooled the six-sensor secure estimator (a corrupted
# roll-angle channel), made perfectly stealthy (Lemma 1 on roll: y_a = -C x_a falsifies the roll
# angle and roll rate consistently, u_a = -K x_a + r_a drives roll), against the encoded loop.
# Expected (spacecraft analyze --json): detected, encoding.detection_delay_s = 0.001,
# alarms.encoding_detector [5.001]; with --set encoding.enabled=false: no alarm.
# Report's 40 s version: --set duration_s=80 --set stealthy_attack.start_s=40
name: stealthy_roll_angle_encoded
description: Lemma-1 stealthy attack on roll at 5 s, encoding on (detected)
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
  target_axis: roll
encoding_detector:
  enabled: true
