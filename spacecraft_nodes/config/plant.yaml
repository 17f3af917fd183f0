# Default ROS parameters of the plant node (SI units).  The orchestrator writes a file like
# this per run from the scenario; use it with: ros2 run spacecraft_nodes plant_node --ros-args --params-file <this file>
plant:
  ros__parameters:
    sample_time_s: 0.1
    model: linear
    inertia_kg_m2:
    - 10.0
    - 12.0
    - 2.0
    sensors: six
    initial_state:
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    integration_substeps: 10
    noise_enabled: true
    gyro_noise_sigma_rad_s: 0.0008726646259971648
    angle_noise_sigma_rad: 0.00017453292519943296
    seed: 0
    # issue 5 (nodes/encoding_layer.py): continuous-time RK4 plant, master Chua circuit, decoder
    continuous_time: false
    continuous_substeps: 4
    chua_enabled: false
    chua_alpha: 15.6
    chua_beta: 28.0
    chua_m0: -1.1428571428571428
    chua_m1: -0.7142857142857143
    chua_bp: 1.0
    chua_time_scale: 50.0
    chua_substeps: 4
    chua_master_initial_state:
    - 0.7066421751857339
    - 0.10477500532338185
    - -1.5406055629535413
    encoding_enabled: false
    encoding_eps: 0.15
    encoding_guard: 0.5
    encoding_xi_bound: 2.3
    encoding_allow_clipping_on_attractor: false
    encoding_start_s: 2.0
    # issue 3 (nodes/fault_layer.py): the scenario's faults list as JSON (degree-based fields, see
    # scenario_faults.py), and /plant/fault_truth from the first sample (else from the first live fault)
    faults_json: '[]'
    publish_fault_truth: false
    use_sim_time: true
    # the authenticated link (graph/secure_link.py; key file and run nonce are set per run)
    link.security.enabled: false
    link.security.key_file: ''
    link.security.run_nonce: ''
    link.security.replay_window: 65536
