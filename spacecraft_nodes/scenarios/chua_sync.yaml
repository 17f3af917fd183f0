# Twin Chua circuits: the master on the plant sends xi over the 1 kHz link every sample;
# the slave on the controller, driven only by the scalar it receives (Pecora-Carroll coupling,
# lc = 8 > lc* = alpha/7 = 2.23), locks onto it.  Encoding off: this run shows the sync alone.
# Expected (spacecraft analyze --json): encoding.sync_error_at_0_3s ~ 3e-4 (< 1e-2),
# encoding.sync_below_1e_2_from_s ~ 0.17 s, encoding.sync_exact_from_s ~ 1.6 s (bit-identical
# circuits from then on); --plots DIR writes encoding_sync.png (xi and xi_hat; |xi - xi_hat|, log).
name: chua_sync
description: master/slave Chua synchronisation over the 1 kHz link (encoding off)
duration_s: 2.0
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
  lc: 8.0
  time_scale: 50.0
