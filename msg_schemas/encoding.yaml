# Nonlinear encoding: twin Chua circuits, encoder/decoder, the Lemma-1 stealthy attacker
# and the residual detector.  Same format as topics.yaml (whose QoS profiles these topics use).
# The link period is the scenario's sample_time_s (1 ms for the 1 kHz link); every topic is
# stamped with the sample time t_k of the link sample it belongs to, and nodes pair messages of
# different topics by that stamp, never by arrival order.  Flags travel as 0.0 / 1.0.
# Framed link (link.frame_samples F > 1, spacecraft_nodes/core/link.py "Frames"): one lockstep
# tick carries F samples; every topic still has one message per link sample, stamped with that
# sample's own time; a command acts D = F - 1 link periods after its stamp (the observer, the
# decoder and the attacker account for it, so every stamp below keeps its meaning).
# Topics of always-on roles are created in every run but only carry messages when the scenario
# enables the layer (observer / chua / encoding / stealthy_attack sections).
schema_version: 1

# Points of the base nodes this layer hooks (spacecraft_nodes/graph/hooks.py; factories in
# spacecraft_nodes/encoding/layer.py): host role -> what the hook does there.
hooks:
  plant: "continuous-time RK4 plant model, master Chua circuit, decodes u_rx = u / (1 + eps xi)"
  network: "carries the sync scalar over the uplink's model; the Lemma-1 stealthy attacker"
  controller: "observer, slave circuit and encoder: sends u_tx = (1 + eps xi_hat)(-K x_hat)"

roles:
  encoding_detector:
    description: >-
      latching alarm on the continuous-time observer's residual ||y - C x_hat|| against mu
      (mu calibrated in a trusted window after the encoding starts, or fixed)
    module: spacecraft_nodes.graph.detector_node
    class: EncodingDetectorNode
    enabled_by: encoding_detector.enabled

topics:
  /plant/chua_sync:
    type: sensor_msgs/msg/JointState
    publishers: [plant]
    subscribers: [network]
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "sample time t_k (the plant's /plant/measurement of the same tick)"
      header.frame_id: "'chua'"
      name: "xi"
      position: >-
        xi(t_k), the first state of the master Chua circuit on the plant (dimensionless, about
        |xi| <= 2.3 on the double scroll); sent to the controller's slave circuit over the link
        every sample while chua.enabled

  /controller/chua_sync:
    type: sensor_msgs/msg/JointState
    publishers: [network]
    subscribers: [controller]
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "as /plant/chua_sync (unchanged by the link)"
      header.frame_id: "'chua'"
      name: "xi"
      position: >-
        the sync scalar as the controller receives it: /plant/chua_sync after the link (same
        delay/loss model as the uplink, its own random stream), dimensionless

  /plant/encoding_guard:
    type: sensor_msgs/msg/JointState
    publishers: [plant]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "stamp of the torque command being decoded (its sample time t_k)"
      header.frame_id: "'decoder'"
      name: "xi xi_used limit count"
      position: >-
        published only for a command whose decoding clipped xi (the guard eps |xi| <= guard):
        xi(t_k) (dimensionless), the clipped value used, the clip level guard/eps, and the number
        of clipped commands so far

  /controller/encoding_guard:
    type: sensor_msgs/msg/JointState
    publishers: [controller]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "sample time t_k of the command being encoded"
      header.frame_id: "'encoder'"
      name: "xi_hat xi_used limit count"
      position: >-
        published only for a sample whose encoding clipped xi_hat (the guard eps |xi_hat| <=
        guard): xi_hat(t_k) (dimensionless), the clipped value used, guard/eps, and the number of
        clipped samples so far

  /controller/residual:
    type: sensor_msgs/msg/JointState
    publishers: [controller]
    subscribers: [encoding_detector]
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "sample time t_k of the measurement y(t_k) it was computed from"
      header.frame_id: "'observer'"
      name: "residual"
      position: >-
        ||y_rx(t_k) - C x_hat(t_k)||, the 2-norm of the observer innovation over all channels
        (mixed rad/s and rad, as the measurement), published for every sample the observer uses

  /controller/estimate:
    type: sensor_msgs/msg/JointState
    publishers: [controller]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "sample time t_k, as /controller/residual"
      header.frame_id: "'body'"
      name: "p q r phi theta psi [xi_hat]"
      position: >-
        the observer's x_hat(t_k) (rates rad/s, angles rad) from which the command of sample k is
        computed, and (with chua.enabled) the slave circuit's xi_hat(t_k) (dimensionless), its
        copy of xi used by the encoder

  /network/stealthy_attack:
    type: sensor_msgs/msg/JointState
    publishers: [network]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "sample time t_k of the slot the injection belongs to"
      header.frame_id: "target axis ('roll', 'pitch' or 'yaw')"
      name: >-
        active u_a_x u_a_y u_a_z y_a_<channel>... x_a_p x_a_q x_a_r x_a_phi x_a_theta x_a_psi
        (one y_a entry per sensor channel, in suite order)
      position: >-
        ground truth of the Lemma-1 attacker, published every sample while stealthy_attack is
        enabled: active (1.0 from the scheduled start), u_a(t_k) = -K x_a + r_a added to the
        torque command (N m), y_a(t_k) = -C x_a added to the measurement (channel units), and the
        attacker's closed-loop copy x_a(t_k) (rad/s, rad); all exactly 0 before the start

  /encoding_detector/alarm:
    type: sensor_msgs/msg/JointState
    publishers: [encoding_detector]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "sample time t_k of the residual it judged"
      header.frame_id: "'encoding_detector'"
      name: "alarm armed mu residual floor"
      position: >-
        alarm (1.0 from the first sample with residual > mu on, latched), armed (1.0 once the
        calibration window has ended), mu (threshold, same unit as the residual; NaN until
        armed when calibrated), the residual judged, and the calibrated floor (max residual in
        the calibration window)
