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
    use_sim_time: true
