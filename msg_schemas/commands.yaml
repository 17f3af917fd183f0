# Live injection: commands, their relay to the nodes and the status answers.
# The JSON envelope (std_msgs/String.data) is validated by spacecraft_nodes/graph/commands.py:
#   {"id": str <= 64 chars, "kind": str, "action": "start" | "change" | "stop",
#    "name": [A-Za-z0-9_.:-]{1,64}, "spec": {...}  (validated by the kind's model; empty for stop)}
# Kinds (spacecraft inject --help lists them with their spec fields):
#   link: {direction: uplink|downlink|both, delay_ticks, jitter_ticks, drop_probability,
#          p_good_to_bad, p_bad_to_good, loss_bad, duplicate_probability}   (target: network)
#   fault: {type: bias|drift|stuck|noise|intermittent, sensor: 1-based number or channel name,
#           one magnitude in the channel's unit (bias_deg_s|bias_deg, drift_deg_s_per_s|
#           drift_deg_per_s, noise_sigma_deg_s|noise_sigma_deg), period_s + duty_cycle
#           (intermittent), optional start_s/end_s (absolute, s)}   (target: plant;
#           fault_diagnosis/scenario.py FaultSpec; ground truth on /plant/fault_truth)
#   sensor_attack: {type: bias|ramp|sinusoid, sensor: 1-based number, channel name or a list,
#           one magnitude (bias_deg|bias_deg_s, slope_deg_per_s|slope_deg_s_per_s,
#           amplitude_deg|amplitude_deg_s + frequency_hz [+ phase_deg]), optional start_s/end_s
#           (absolute, s)}   (target: network; secure_estimation/scenario.py SensorAttackSpec; ground truth
#           on /network/attack_truth; replay attacks only from the scenario)
#   stealthy_attack: {r_a_n_m, target_axis: roll|pitch|yaw, optional start_s/end_s (absolute, s)}
#           (target: network; encoding/scenario.py StealthyAttackCommand; one at a time, the
#           scenario's own is named "scenario"; ground truth on /network/stealthy_attack)
#   the layers declare their kinds in spacecraft_nodes/<layer>/layer.py (Layer.command_kinds).
roles:
  commander:
    description: "any external publisher of commands (spacecraft inject, a user's script); not started by the orchestrator"

topics:
  /sim/command:
    type: std_msgs/msg/String
    # network: its live parameters, sent as the equivalent command (graph/live_parameters.py)
    publishers: [commander, network]
    subscribers: []
    qos: infrastructure
    record: true
    lockstep: false
    fields:
      data: "one JSON command (envelope above), at most 16384 bytes; validated on receipt by sim_driver"

  /sim/command_status:
    type: std_msgs/msg/String
    publishers: [sim_driver, plant, network]
    subscribers: []
    # transient local: each answering node keeps its last 100 answers, so a commander whose
    # reader matches that node's writer only after the answer was sent still receives it
    qos: {reliability: reliable, durability: transient_local, history: keep_last, depth: 100}
    record: true
    lockstep: false
    fields:
      data: >-
        JSON {"id", "name", "kind", "action", "status", ...}: the driver answers every command with
        "accepted" (with "tick" and "t_s", when it takes effect) or "rejected" (with "reason");
        the target node then reports "applied" (with "tick") or "failed" (with "reason"), adding "role"

  /plant/command:
    type: std_msgs/msg/String
    publishers: [sim_driver]
    subscribers: [plant]
    qos: lockstep
    record: true
    lockstep: true
    fields:
      data: "a validated command for the plant, with \"tick\" and \"t_s\" added: applied from that tick on"

  /network/command:
    type: std_msgs/msg/String
    publishers: [sim_driver]
    subscribers: [network]
    qos: lockstep
    record: true
    lockstep: true
    fields:
      data: "a validated command for the network, with \"tick\" and \"t_s\" added: applied from that tick on"
