# Default ROS parameters of the network node (SI units).  The orchestrator writes a file like
# this per run from the scenario; use it with: ros2 run spacecraft_nodes network_node --ros-args --params-file <this file>
network:
  ros__parameters:
    sample_time_s: 0.1
    uplink_delay_ticks: 0
    uplink_jitter_ticks: 0
    uplink_drop_probability: 0.0
    uplink_p_good_to_bad: 0.0
    uplink_p_bad_to_good: 1.0
    uplink_loss_bad: 1.0
    uplink_duplicate_probability: 0.0
    downlink_delay_ticks: 0
    downlink_jitter_ticks: 0
    downlink_drop_probability: 0.0
    downlink_p_good_to_bad: 0.0
    downlink_p_bad_to_good: 1.0
    downlink_loss_bad: 1.0
    downlink_duplicate_probability: 0.0
    seed: 0
    use_sim_time: true
