# Nonlinear encoding at zero performance cost: u_tx = (1 + eps xi_hat)(-K x_hat) at the
# controller, u_rx = u_tx / (1 + eps xi) at the plant, eps = 0.15 from 2 s (after the slave has
# locked), no attack.  Expected: no alarm, residual at the float64 floor; and against the same run
# unencoded the plant trajectories agree to far better than 1e-9 relative:
#   spacecraft run encoding_no_attack --in-process --bag bags/on
#   spacecraft run encoding_no_attack --in-process --set encoding.enabled=false --bag bags/off
#   spacecraft compare bags/off bags/on --json      # trajectory.relative_difference
# Report's 40 s version: --set duration_s=80
name: encoding_no_attack
description: encoded attitude loop over the 1 kHz link, no attack (zero-cost check)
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
encoding_detector:
  enabled: true
