# The radio link's own reporting.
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
