name: uio_pitch_gyro_bias
description: +0.3 deg/s bias on the pitch gyro at 40 s - UIO locks on it, gyro_q isolated
duration_s: 120.0
sample_time_s: 0.1
seed: 9
plant:
  model: linear
  inertia_kg_m2:
  - 10.0
  - 12.0
  - 2.0
  sensors: six
  initial_rate_deg_s:
  - 0.0
  - 0.0
  - 0.0
  initial_attitude_deg:
  - 0.0
  - 0.0
  - 0.0
  integration_substeps: 10
controller:
  natural_frequency_rad_s: 0.1
  damping_ratio: 0.8
  model_inertia_kg_m2:
  - 10.0
  - 12.0
  - 2.0
  state_source: measurement
noise:
  enabled: true
  gyro_sigma_deg_s: 0.05
  angle_sigma_deg: 0.01
link:
  uplink:
    delay_ticks: 0
    latency_s: 0.0
    jitter_ticks: 0
    drop_probability: 0.0
    p_good_to_bad: 0.0
    p_bad_to_good: 1.0
    loss_bad: 1.0
    duplicate_probability: 0.0
  downlink:
    delay_ticks: 0
    latency_s: 0.0
    jitter_ticks: 0
    drop_probability: 0.0
    p_good_to_bad: 0.0
    p_bad_to_good: 1.0
    loss_bad: 1.0
    duplicate_probability: 0.0
  security:
    enabled: false
    key_file: ''
    replay_window: 65536
events: []
secure_estimator:
  enabled: false
  attacks: 1
  decay_radius: 0.9
  process_weight: 1.0
  measurement_weight: 1.0
  ambiguity_tolerance: 1.0e-09
  initial_rate_deg_s:
  - 0.0
  - 0.0
  - 0.0
  initial_attitude_deg:
  - 0.0
  - 0.0
  - 0.0
  noise_bound_sigmas: 2.0
  gyro_noise_bound_deg_s: null
  angle_noise_bound_deg: null
  initial_error_bound_deg: null
  mode: recursive
  window_samples: null
sensor_attacks: []
observer:
  enabled: false
  poles_rad_s:
  - -5.0
  - -5.0
  - -5.0
  - -4.0
  - -4.0
  - -4.0
  starts_at_truth: true
  substeps: 4
chua:
  enabled: false
  alpha: 15.6
  beta: 28.0
  m0: -1.1428571428571428
  m1: -0.7142857142857143
  bp: 1.0
  time_scale: 50.0
  lc: 8.0
  coupling: pecora_carroll
  substeps: 4
  master_initial_state: null
  slave_initial_state:
  - 0.0
  - 0.0
  - 0.0
encoding:
  enabled: false
  eps: 0.15
  guard: 0.5
  xi_bound: 2.3
  allow_clipping_on_attractor: false
  start_s: 2.0
stealthy_attack:
  enabled: false
  start_s: 40.0
  end_s: null
  r_a_n_m: 1.0
  target_axis: pitch
encoding_detector:
  enabled: false
  mu: null
  mu_factor: 1000.0
  mu_min: 1.0e-10
  calibration_start_s: null
  calibration_window_s: 0.5
faults:
- type: bias
  sensor: 2
  start_s: 40.0
  end_s: null
  bias_deg: null
  bias_deg_s: 0.3
  drift_deg_per_s: null
  drift_deg_s_per_s: null
  noise_sigma_deg: null
  noise_sigma_deg_s: null
  period_s: null
  duty_cycle: null
uio:
  enabled: true
  inertia_uncertainty: 0.6
  unmodelled_acceleration_sigma_rad_s2: 1.0e-05
  outlier_gate_sigma: 3.0
  known_initial_state: true
  initial_rate_sigma_deg_s: 1.0e-06
  initial_attitude_sigma_deg: 1.0e-06
detector:
  enabled: true
  k_sigma: 4.0
  confirm_samples: 2
  clear_hold_s: 2.0
