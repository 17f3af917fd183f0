# The authenticated link (link.security, spacecraft_nodes/core/sdls.py) and the run's roster
# (spacecraft_nodes/graph/trust.py).
#
# With link.security.enabled the plant seals every sensor sample into a frame and the network
# carries frames, not samples: the controller opens them and publishes the accepted sample as
# /controller/measurement (its own subscription and the secure estimator take it from there);
# the controller seals every torque command and the plant opens it and publishes the accepted
# command as /plant/torque_cmd.  The network cannot read, change or forge a sample any more; what
# it does to a frame is refused by the receiver and counted on /plant/link_security and
# /controller/link_security.  The frames themselves are not recorded: their octets differ in
# every run (fresh keys), while the samples on both sides of the link are.  The topics belong to
# always-on roles, so they exist in every run and carry messages only with link.security.enabled.
#
# Frame layout (data, octets): SPI (2, big-endian) | IV (12) = sequence number, big-endian |
# AES-256-GCM ciphertext of the sample | MAC (16).  Sample: stamp_ns (int64, big-endian) then the
# values as big-endian float64 (spacecraft_nodes/core/link_payload.py).
topics:
  /plant/sensor_frame:
    type: std_msgs/msg/UInt8MultiArray
    publishers: [plant]
    subscribers: [network]
    qos: lockstep
    record: false
    lockstep: true
    fields:
      data: "a sealed frame (uplink security association) of the plant's sensor sample y(k): stamp t_k, values in /plant/measurement's channel order (rad/s, rad)"

  /controller/sensor_frame:
    type: std_msgs/msg/UInt8MultiArray
    publishers: [network]
    subscribers: [controller]
    qos: lockstep
    record: false
    lockstep: true
    fields:
      data: "a frame of /plant/sensor_frame after the link (delayed, lost, duplicated, reordered, or tampered with, replayed or forged by the network's attackers)"

  /controller/command_frame:
    type: std_msgs/msg/UInt8MultiArray
    publishers: [controller]
    subscribers: [network]
    qos: lockstep
    record: false
    lockstep: true
    fields:
      data: "a sealed frame (downlink security association) of the torque command /controller/torque_cmd: stamp, torque x y z (N m)"

  /plant/command_frame:
    type: std_msgs/msg/UInt8MultiArray
    publishers: [network]
    subscribers: [plant]
    qos: lockstep
    record: false
    lockstep: true
    fields:
      data: "a frame of /controller/command_frame after the link (as /controller/sensor_frame)"

  /plant/link_security:
    type: sensor_msgs/msg/JointState
    publishers: [plant]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "simulation time of the tick in which the receiver refused a frame (one message per refused frame)"
      name: "accepted malformed unknown_spi bad_mac replayed out_of_window"
      position: "cumulative counts of downlink (torque) frames the plant accepted and refused, by reason"

  /controller/link_security:
    type: sensor_msgs/msg/JointState
    publishers: [controller]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "sample time in the refused frame's clear header (not verified), or of the newest accepted sample if later (one message per refused frame)"
      name: "as /plant/link_security"
      position: "cumulative counts of uplink (sensor) frames the controller accepted and refused, by reason"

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

# With link.security.enabled the network carries frames: the samples after the link come from
# the receiving end of each security association.
overrides:
  link.security.enabled:
    /plant/measurement: {subscribers: [uio]}
    /controller/measurement: {publishers: [controller]}
    /controller/torque_cmd: {subscribers: [secure_estimator]}
    /plant/torque_cmd: {publishers: [plant]}
