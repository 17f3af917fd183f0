# Default ROS parameters of the controller node (SI units).  The orchestrator writes a file like
# this per run from the scenario; use it with: ros2 run spacecraft_nodes controller_node --ros-args --params-file <this file>
controller:
  ros__parameters:
    model_inertia_kg_m2:
    - 10.0
    - 12.0
    - 2.0
    natural_frequency_rad_s: 0.1
    damping_ratio: 0.8
    sensors: six
    state_source: measurement
    sample_time_s: 0.1
    observer_enabled: false
    observer_poles_rad_s:
    - -5.0
    - -5.0
    - -5.0
    - -4.0
    - -4.0
    - -4.0
    observer_initial_state:
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    observer_substeps: 4
    chua_enabled: false
    chua_alpha: 15.6
    chua_beta: 28.0
    chua_m0: -1.1428571428571428
    chua_m1: -0.7142857142857143
    chua_bp: 1.0
    chua_time_scale: 50.0
    chua_substeps: 4
    chua_lc: 8.0
    chua_coupling: pecora_carroll
    chua_slave_initial_state:
    - 0.0
    - 0.0
    - 0.0
    encoding_enabled: false
    encoding_eps: 0.15
    encoding_guard: 0.5
    encoding_xi_bound: 2.3
    encoding_allow_clipping_on_attractor: false
    encoding_start_s: 2.0
    use_sim_time: true
    # the authenticated link (graph/secure_link.py; key file and run nonce are set per run)
    link.security.enabled: false
    link.security.key_file: ''
    link.security.run_nonce: ''
    link.security.replay_window: 65536
