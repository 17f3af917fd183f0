# Fault diagnosis: sensor faults injected by the plant, the unknown-input observer (uio)
# and the generic residual detector.  Same format as topics.yaml (whose QoS profiles these topics
# use).  Sensor numbers are 1-based in suite order; every value is SI, in the channel's unit:
# rad/s for gyro_*, rad for angle_*, sum_*, lead_*, lag_*.  Every message is stamped with the
# sample time t_k of the measurement it belongs to; nodes pair topics by that stamp, never by
# arrival order.  Flags travel as 0.0 / 1.0.
#
# /plant/fault_truth belongs to the always-on plant role, so it has no enabled_by: the topic exists
# in every run and carries messages while the plant's faults.publish_truth is on (scenario faults,
# uio or detector enabled) or once a live `fault` command has been applied.
#
# The detector is generic (spacecraft_nodes/graph/detector_node.py, also the encoding_detector role):
# it thresholds the residual topics of one or more sources.  A layer adds its residual as a source
# with one contract line - `detector` in its residual topic's subscribers (a JointState: one
# channel per name, residual in position, stamped t_k) - and the detector parameters
# detector.sources += [<name>], detector.<name>.topic, detector.<name>.sigma (noise std per
# channel, SI), detector.<name>.floor (absolute lower bound of mu, SI; 0 = none).
schema_version: 1

# Points of the base nodes this layer hooks (spacecraft_nodes/graph/hooks.py; factories in
# spacecraft_nodes/fault_diagnosis/layer.py): host role -> what the hook does there.
hooks:
  plant: "sensor faults on the sample, y = C x + n + D_f a(k); ground truth; command kind fault"

roles:
  uio:
    description: >-
      unknown-input observer for sensor faults (bank of two known-input Kalman-gain observers,
      core/uio.py) on the plant's measurement and the torque the plant held: state estimate,
      fault reconstruction a_hat per channel, residual
    module: spacecraft_nodes.fault_diagnosis.uio_node
    class: UioNode
    enabled_by: uio.enabled
  detector:
    description: >-
      per-channel alarms on residuals (mu_i = k_sigma sigma_i, confirmation, isolation, latching,
      clear events; core/detector.py), from one or more configured residual sources
    module: spacecraft_nodes.graph.detector_node
    class: DetectorNode
    enabled_by: detector.enabled

topics:
  /plant/fault_truth:
    type: sensor_msgs/msg/JointState
    publishers: [plant]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    fields:
      header.stamp: "sample time t_k of the plant sample the faults were applied to"
      header.frame_id: "sensor suite name ('six', 'nine' or 'compact')"
      name: >-
        the sensor channel ids in suite order (as /plant/measurement), then 'active_<channel>'
        for each of them
      position: >-
        a_i(k) = y_i(k) - (C_i x(k) + n_i(k)), the fault value the plant added to channel i of
        sample k (ground truth of every scheduled and live fault), in the channel's unit (rad/s,
        rad); exactly 0 where no fault is active.  Then active_i (1.0 while a fault is active on
        channel i - also when its value happens to be 0, e.g. the onset sample of a stuck-at or
        a bias of 0 - else 0.0; dimensionless).  Published once per sample

  /uio/state:
    type: sensor_msgs/msg/JointState
    publishers: [uio]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    enabled_by: uio.enabled
    fields:
      header.stamp: "sample time t_k of the measurement y(k) it belongs to"
      header.frame_id: "'body'"
      name: "p q r phi theta psi"
      position: >-
        robust observer's state estimate x_hat(k), predicted from the samples before k (rates
        rad/s, angles rad); the faulty channels under the fault hypothesis are left out of its
        updates, so it follows the true motion through a sensor fault

  /uio/fault_estimate:
    type: sensor_msgs/msg/JointState
    publishers: [uio]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    enabled_by: uio.enabled
    fields:
      header.stamp: "t_k, as /uio/state"
      header.frame_id: "sensor suite name"
      name: "sensor channel ids in suite order"
      position: >-
        fault reconstruction a_hat_i(k) per channel, in the channel's unit (rad/s, rad):
        y_i(k) - C_i x_hat_nominal(k) on a channel under the fault hypothesis (D_f = its unit
        column, B_f = 0), the residual elsewhere (no fault hypothesised there)

  /uio/residual:
    type: sensor_msgs/msg/JointState
    publishers: [uio]
    subscribers: [detector]
    qos: lockstep
    record: true
    lockstep: true
    enabled_by: uio.enabled
    fields:
      header.stamp: "t_k, as /uio/state"
      header.frame_id: "sensor suite name"
      name: "sensor channel ids in suite order"
      position: >-
        r_i(k) = y_i(k) - C_i x_hat(k), the robust observer's innovation per channel, in the
        channel's unit (rad/s, rad): the detector's input (white, std ~ the sensor noise when
        fault-free)

  /detector/alarm:
    type: sensor_msgs/msg/JointState
    publishers: [detector]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    enabled_by: detector.enabled
    fields:
      header.stamp: "sample time t_k of the residual sample it judged"
      header.frame_id: "the source whose residual was judged (e.g. 'uio')"
      name: "alarm, then '<source>/<channel>' for every channel of that source (e.g. 'uio/gyro_q')"
      position: >-
        alarm: 1.0 while any channel of any source has an active alarm, else 0.0; per channel:
        1.0 from the sample that completed the confirmation (confirm_samples consecutive |r| >
        mu) until the sample that ends the clear hold (clear_hold_s at or below mu), else 0.0
        (dimensionless).  One message per judged residual sample

  /detector/events:
    type: std_msgs/msg/String
    publishers: [detector]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    enabled_by: detector.enabled
    fields:
      data: >-
        one JSON object per event: {"kind": "alarm" | "cleared", "source", "topic", "channel"
        (0-based index), "channel_name", "t_s" (s, the stamp of the sample that completed the
        decision), "stamp_ns" (ns, same), "onset_s" (s: first sample of the confirming run /
        of the quiet period), "residual" and "threshold" (the channel's SI unit), "active" (the
        '<source>/<channel>' names whose alarm is active after the event: the isolated channels)}

  /detector/thresholds:
    type: sensor_msgs/msg/JointState
    publishers: [detector]
    subscribers: []
    qos: lockstep
    record: true
    lockstep: true
    enabled_by: detector.enabled
    fields:
      header.stamp: "t_k of the first residual sample of the source (published once per source)"
      header.frame_id: "the source"
      name: "'<source>/<channel>' for every channel of the source"
      position: "mu_i = max(k_sigma sigma_i, floor_i), in the channel's unit (rad/s, rad)"
