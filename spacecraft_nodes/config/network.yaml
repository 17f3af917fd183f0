# Default ROS parameters of the network node (SI units).  The orchestrator writes a file like
# this per run from the scenario; use it with: ros2 run spacecraft_nodes network_node --ros-args --params-file <this file>
# Exception to SI: sensor_attacks_json holds the scenario's sensor_attacks list as JSON, with its
# degree-based fields (e.g. [{"type": "bias", "sensor": 4, "start_s": 40.0, "bias_deg": 5.0}]),
# validated by spacecraft_nodes/secure_estimation/scenario.py - the same schema as a live attack command.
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
    sensors: six
    sensor_attacks_json: '[]'
    publish_attack_truth: false
    # issue 5 (nodes/encoding_layer.py): Lemma-1 stealthy attacker (knows the controller model and gains)
    stealthy_attack_enabled: false
    stealthy_attack_start_s: 40.0
    stealthy_attack_r_a_n_m: 1.0
    stealthy_attack_target_axis: pitch
    stealthy_attack_model_inertia_kg_m2:
    - 10.0
    - 12.0
    - 2.0
    stealthy_attack_natural_frequency_rad_s: 0.1
    stealthy_attack_damping_ratio: 0.8
    stealthy_attack_sensors: six
    use_sim_time: true
    # the authenticated link: frames instead of samples (graph/secure_link.py)
    link.security.enabled: false
