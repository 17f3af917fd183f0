# Secure state estimation: the secure_estimator role, its outputs, and the ground truth
# of the sensor attacks the network applies.  Same format as topics.yaml (whose QoS profiles these
# topics use).  Sensor numbers are 1-based in suite order (sensor 4 = angle_phi of 'six').
schema_version: 1

# Points of the base nodes this layer hooks (spacecraft_nodes/graph/hooks.py; factories in
# spacecraft_nodes/secure_estimation/layer.py): host role -> what the hook does there.
hooks:
  network: "sensor attacks on the uplink, y_i + a_i(k); ground truth; command kind sensor_attack"

roles:
  secure_estimator:
    description: >-
      secure state estimation under sensor attacks (Chong-Wakaiki-Hespanha observer bank and
      argmin-pi decoder) on the measurement the controller receives and the torque commands
    module: spacecraft_nodes.secure_estimation.secure_estimator_node
    class: SecureEstimatorNode
    enabled_by: secure_estimator.enabled

topics:
  /network/attack_truth:
    type: sensor_msgs/msg/JointState
    publishers: [network]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "sample time t_k of the plant sample the offsets were added to"
      header.frame_id: "sensor suite name ('six', 'nine' or 'compact')"
      name: "sensor channel ids in suite order, as /plant/measurement"
      position: >-
        a_i(k) the network added to channel i of sample k on its way to the controller
        (y_i = C_i x + noise + a_i), in the channel's unit: rad/s for gyro_*, rad for angle_*,
        sum_*, lead_*, lag_*; exactly 0 where no attack is active.  Published once per plant
        sample, also for samples the link then drops, whenever the scenario schedules sensor
        attacks or runs the secure estimator (network parameter sensor_attacks.publish_truth)

  /secure_estimator/state:
    type: sensor_msgs/msg/JointState
    publishers: [secure_estimator]
    subscribers: [controller]   # fed back with controller.state_source: secure_estimate
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "sample time t_k of the measurement y(k) it was computed from"
      header.frame_id: "'body'"
      name: "p q r phi theta psi"
      position: "secure estimate x_hat(k) = x_hat_sigma(k)(k): rates in rad/s, angles in rad"

  /secure_estimator/trusted_subset:
    type: sensor_msgs/msg/JointState
    publishers: [secure_estimator]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "t_k, as /secure_estimator/state"
      header.frame_id: "sensor suite name"
      name: "sensor channel ids in suite order"
      position: "1.0 if the sensor is in the trusted subset sigma(k) = argmin_S pi_S(k), else 0.0 (dimensionless)"

  /secure_estimator/suspected_sensors:
    type: sensor_msgs/msg/JointState
    publishers: [secure_estimator]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "t_k, as /secure_estimator/state"
      header.frame_id: "sensor suite name"
      name: "sensor channel ids in suite order"
      position: >-
        1.0 for each sensor left out of sigma(k) when the minimum of pi is unambiguous (second
        smallest score more than ambiguity_tolerance above the smallest), else 0.0 - all zero
        while several subsets are equally consistent (dimensionless)

  /secure_estimator/scores:
    type: sensor_msgs/msg/JointState
    publishers: [secure_estimator]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "t_k, as /secure_estimator/state"
      header.frame_id: "sensor suite name"
      name: >-
        one entry per candidate (N-M)-sensor subset S, named by the sensors it leaves out:
        'excl_4' (M = 1), 'excl_1_2' (M = 2); in the estimator's subset order
      position: >-
        pi_S(k) = max over observable (N-2M)-subsets P of S of ||x_hat_S(k) - x_hat_P(k)||_2, the
        Euclidean norm over the state mixing rad/s and rad as in the paper (so: rad-equivalent)
