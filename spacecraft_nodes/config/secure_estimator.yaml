# Default ROS parameters of the secure-estimator node (SI units).  The orchestrator writes a file
# like this per run from the scenario's secure_estimator section; use it with:
#   ros2 run spacecraft_nodes secure_estimator_node --ros-args --params-file <this file>
#   sensors               sensor suite of the measurement: six, nine or compact
#   model_inertia_kg_m2   the estimator's model (the controller's model inertia)
#   attacks               attack budget M (at most M sensors attacked at once)
#   decay_radius, process_weight, measurement_weight   observer gain design (every error pole
#                         inside |z| < decay_radius; Kalman-type gain with Q = q I, R = r I)
#   ambiguity_tolerance   pi_S closer than this to the minimum count as a tie (units of pi_S)
#   initial_state         common observer start x_hat(0): p q r (rad/s), phi theta psi (rad)
#   input_delay_ticks     fixed link delay from a sample to the torque it causes (uplink + downlink)
secure_estimator:
  ros__parameters:
    sample_time_s: 0.1
    sensors: six
    model_inertia_kg_m2:
    - 10.0
    - 12.0
    - 2.0
    attacks: 1
    decay_radius: 0.9
    process_weight: 1.0
    measurement_weight: 1.0
    ambiguity_tolerance: 1.0e-09
    initial_state:
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    input_delay_ticks: 0
    use_sim_time: true
