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
    use_sim_time: true
