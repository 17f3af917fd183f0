# The topic contract of the spacecraft_nodes graph.
#
# Nodes, the recorder, the analysis and the tests all read this file
# (spacecraft_nodes/graph/contract.py).  A node may publish only what is listed here under its role;
# tests/integration/test_contract.py fails otherwise.
#
# Per topic:
#   type         ROS interface type, package/msg/Name (std_msgs and common_interfaces only)
#   publishers   roles that publish it (a role is the node's default name)
#   subscribers  roles whose subscription takes part in the lockstep barrier
#                (the recorder is added automatically for every topic with record: true);
#                only the roles running in a given scenario count
#
# Each layer adds its roles and topics in a file of its own beside this one (same format).
#   qos          reliability, durability, history, depth
#   record       written to the bag by the recorder
#   lockstep     counted by the lockstep barrier (every data topic is; infrastructure is not)
#   enabled_by   optional scenario path (e.g. encoding.enabled): the topic exists only when true
#   absolute     the name is global, never prefixed by a node's namespace (what ROS defines
#                globally: /rosout, /parameter_events, /diagnostics); every other name is created
#                relative (plant/measurement), so a node in namespace /sc1 uses /sc1/plant/measurement
#                (graph/contract.py resolve_name; the default namespace / gives the names below)
#   pack         false: never packed into frames (a framed run, link.frame_samples > 1, sends each
#                lockstep data topic of the nodes as one std_msgs/msg/UInt8MultiArray per callback
#                on <topic>/frames, spacecraft_nodes/graph/frame_packing.py); for topics generic
#                tools read
#   fields       what each field carries, with its unit; every sample carries its sample time
#                in header.stamp (simulation time, the /clock of the tick it was sampled in)
schema_version: 1

# Roles: module/class run the node (python -m <module>, or <class> in-process); enabled_by names a
# scenario field that must be true for the role to run (always-on roles have none).
roles:
  sim_driver: "orchestrator: publishes /clock one tick at a time and the scenario's events"
  recorder: "orchestrator: writes every recorded topic to the rosbag2 (MCAP) directory"
  plant:
    description: "truth dynamics, sensors"
    module: spacecraft_nodes.graph.plant_node
    class: PlantNode
  network:
    description: "the radio link, both directions: delay (ticks) and seeded drops"
    module: spacecraft_nodes.graph.network_node
    class: NetworkNode
  controller:
    description: "inertia-scaled PD law on the received measurement"
    module: spacecraft_nodes.graph.controller_node
    class: ControllerNode

qos_profiles:
  lockstep: {reliability: reliable, durability: volatile, history: keep_last, depth: 1000}
  latched: {reliability: reliable, durability: transient_local, history: keep_last, depth: 1}
  infrastructure: {reliability: reliable, durability: volatile, history: keep_last, depth: 1000}

topics:
  /clock:
    type: rosgraph_msgs/msg/Clock
    publishers: [sim_driver]
    subscribers: [plant]
    qos: lockstep
    record: true
    lockstep: true
    fields:
      clock: >-
        simulation time t_k = k * sample_time_s of tick k (s, ns); with link.frame_samples F > 1
        one tick per frame, at the time of the frame's last sample, t = k F sample_time_s

  /guidance/attitude_reference:
    type: geometry_msgs/msg/Vector3Stamped
    publishers: [sim_driver]
    subscribers: [controller]
    qos: latched
    record: true
    lockstep: true
    fields:
      header.stamp: "simulation time from which the reference applies"
      header.frame_id: "'body'"
      vector.x: "roll reference phi_ref, rad"
      vector.y: "pitch reference theta_ref, rad"
      vector.z: "yaw reference psi_ref, rad"

  /plant/measurement:
    type: sensor_msgs/msg/JointState
    publishers: [plant]
    subscribers: [network, uio]
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "sample time t_k"
      header.frame_id: "sensor suite name ('six' or 'nine')"
      name: "sensor channel ids in suite order: gyro_p gyro_q gyro_r angle_phi angle_theta angle_psi [sum_phi_theta sum_theta_psi sum_phi_psi]"
      position: "measured value per channel: rad/s for gyro_*, rad for angle_* and sum_*"

  /controller/measurement:
    type: sensor_msgs/msg/JointState
    publishers: [network]
    subscribers: [controller, secure_estimator]
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "sample time t_k of the plant's sample (unchanged by the link)"
      header.frame_id: "sensor suite name"
      name: "as /plant/measurement"
      position: "as /plant/measurement plus the sensor attacks of /network/attack_truth, after the link (delayed, possibly dropped)"
      encoding: "with the Lemma-1 attacker (encoding.yaml), plus y_a of /network/stealthy_attack"

  /controller/torque_cmd:
    type: geometry_msgs/msg/WrenchStamped
    publishers: [controller]
    subscribers: [network, secure_estimator]
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "sample time of the measurement the command was computed from"
      header.frame_id: "'body'"
      wrench.torque.x: "roll reaction-wheel torque command, N m"
      wrench.torque.y: "pitch torque command, N m"
      wrench.torque.z: "yaw torque command, N m"
      wrench.force: "unused, zero"
      encoding: "with encoding.enabled, the encoded u_tx = (1 + eps xi_hat) u (encoding.yaml)"

  /plant/torque_cmd:
    type: geometry_msgs/msg/WrenchStamped
    publishers: [network]
    subscribers: [plant]
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "as /controller/torque_cmd (unchanged by the link)"
      wrench.torque: "as /controller/torque_cmd, after the link, N m"
      encoding: "with the Lemma-1 attacker, plus u_a of /network/stealthy_attack (encoding.yaml)"

  /plant/torque_applied:
    type: geometry_msgs/msg/WrenchStamped
    publishers: [plant]
    subscribers: [uio]
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "start t_k of the interval [t_k, t_k+1) over which the torque was held"
      wrench.torque: "torque actually applied by the wheels over that interval (zero-order hold), N m"
      encoding: "with encoding.enabled, the decoded u_rx = /plant/torque_cmd / (1 + eps xi) (encoding.yaml)"

  /plant/state_truth:
    type: sensor_msgs/msg/JointState
    publishers: [plant]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "t_k"
      name: "p q r phi theta psi"
      position: "true state x(t_k): rates in rad/s, angles in rad"

  /sim/ack:
    type: std_msgs/msg/String
    publishers: [plant, network, controller, secure_estimator, encoding_detector, uio, detector]
    subscribers: [sim_driver]
    qos: infrastructure
    record: false
    lockstep: false
    fields:
      data: >-
        JSON {"role", "ready", "pub": {topic: count}, "sub": {topic: count}} with the node's
        cumulative message counts, sent after every lockstep callback; the driver advances the
        clock once every published message has been received by every subscriber.  A node process
        the orchestrator started sends the same counts over its inherited ack socket instead
        (spacecraft_nodes/graph/ack_channel.py), and the driver then ignores /sim/ack for its role.

  /sim/roster:
    type: std_msgs/msg/String
    publishers: [sim_driver, recorder, plant, network, controller, secure_estimator, encoding_detector, uio, detector]
    subscribers: []
    # transient local, so that late joiners get every identity; deep, because all writers share the
    # one instance of a keyless topic and a reader of depth 1 would keep only the newest of them
    qos: {reliability: reliable, durability: transient_local, history: keep_last, depth: 200}
    record: false
    lockstep: false
    infrastructure: true
    fields:
      data: >-
        JSON hello {"kind": "hello", "roles", "nonce", "tag"} or identity {"kind": "identity",
        "roles", "prefix", "tag"}, tag = HMAC-SHA256 with the run secret (graph/trust.py): the run's
        participants prove that they belong to the run; every node then admits messages only from
        the participants proven for the topic's publisher roles

  /rosout:
    absolute: true
    type: rcl_interfaces/msg/Log
    publishers: [sim_driver, recorder, plant, network, controller, secure_estimator, encoding_detector, uio, detector]
    subscribers: []
    qos: infrastructure
    record: true
    lockstep: false
    infrastructure: true
    fields:
      "*": >-
        ROS logging, recorded beside the data at the simulation time of the tick in progress (only
        the run's own participants' lines, like every recorded topic); wall-clock stamps, so the
        one topic that differs between two runs of a scenario: spacecraft_nodes.bag.read_bag keeps
        it apart (RunData.logs)

  /parameter_events:
    absolute: true
    type: rcl_interfaces/msg/ParameterEvent
    publishers: [sim_driver, recorder, plant, network, controller, secure_estimator, encoding_detector, uio, detector]
    subscribers: []
    qos: infrastructure
    record: false
    lockstep: false
    infrastructure: true
    fields:
      "*": "ROS parameter changes"

  /diagnostics:
    type: diagnostic_msgs/msg/DiagnosticArray
    publishers: [network, detector, encoding_detector, secure_estimator]
    subscribers: []
    qos: lockstep
    pack: false
    # the standard status topic, for generic tools (Foxglove's diagnostics panel,
    # rqt_runtime_monitor) and `spacecraft analyze`'s diagnostics section; lockstep and recorded,
    # so the bag holds every report.  Relative like every lockstep topic: a graph in the default
    # namespace publishes the conventional /diagnostics, one under --namespace sc1 its own
    # /sc1/diagnostics (what a namespaced robot's aggregator reads): an absolute name would put
    # every spacecraft's statuses, all named alike, into each member's bag and barrier.  A node publishes all of its
    # statuses on every change of a level or message and otherwise once per second of simulation
    # time (spacecraft_nodes/core/diagnostics.py), never per sample: the per-sample values stay on
    # the JointState topics (/network/link_stats, /detector/alarm, /encoding_detector/alarm,
    # /secure_estimator/*), which the analysis and the plots read
    record: true
    lockstep: true
    fields:
      header.stamp: "sample time t_k of the sample that triggered the report"
      status: >-
        one DiagnosticStatus per thing reported, name "<role>: <what>", level OK/WARN/ERROR,
        key-values with the unit in the key (spacecraft_nodes/core/diagnostics.py, link_health.py).
        network (every 1 s of simulation time, at the slot that ends the period): "network: uplink"
        / "network: downlink", ERROR when no message was offered or none delivered in the period,
        WARN when at least 10 % were lost, else OK; values period_offered, period_delivered,
        period_dropped and the cumulative /network/link_stats counts.
        detector: "detector: <source>/<channel>" (e.g. "detector: uio/gyro_q"), hardware_id the
        channel, ERROR while its alarm is active, WARN while |r| > mu unconfirmed, else OK; values
        residual_<unit>, mu_<unit> (unit rad_s for gyro_*, rad otherwise), first_alarm_s (s, nan
        before the first alarm).
        encoding_detector: "encoding_detector: residual", ERROR once latched, WARN while mu is
        being calibrated, else OK; values residual_si, mu_si (2-norm over rad and rad/s
        channels), armed (0/1), alarm_s.
        secure_estimator: "secure_estimator: verdict", ERROR while a sensor is suspected, else OK
        (also while the smallest score is a tie); values trusted_subset, suspected_sensors,
        residual_flagged (channel names, space-separated); and "secure_estimator: <channel>" per
        sensor, ERROR while suspected; value residual_flagged (0/1)
