# The radio link's own reporting, and its authenticated frames.
#
# The authenticated link (link.security, spacecraft_nodes/core/sdls.py, graph/secure_link.py).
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
# Frame layout (data, octets): time header = the sample's stamp_ns (8, int64 big-endian; clear, so
# the network can slot the frame, and authenticated) | SPI (2, big-endian) | IV (12) = sequence
# number, big-endian | AES-256-GCM ciphertext of the values (float64 big-endian) | MAC (16)
# (spacecraft_nodes/core/sdls.py, core/link_payload.py).
topics:
  /network/link_stats:
    type: sensor_msgs/msg/JointState
    publishers: [network]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "sample time t_k of the slot (published when slot k opens)"
      name: >-
        {uplink,downlink}_{offered, delivered, dropped, duplicated, reordered, in_flight,
        mean_latency_ticks, bad_state}
      position: >-
        cumulative counts of messages since the start (offered, delivered, dropped, duplicated,
        reordered = delivered after a later-offered one), messages in flight now, mean delivered
        latency in ticks, and the Gilbert-Elliott state (1 = Bad, 0 = Good)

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

# With link.security.enabled the network carries frames: the samples after the link come from
# the receiving end of each security association.
overrides:
  link.security.enabled:
    /plant/measurement: {subscribers: [uio]}
    /controller/measurement: {publishers: [controller]}
    /controller/torque_cmd: {subscribers: [secure_estimator]}
    /plant/torque_cmd: {publishers: [plant]}
