# Default ROS parameters of the UIO node (issue 3, SI units).  The orchestrator writes a file like
# this per run from the scenario's uio, detector, noise, plant and controller sections; use it with:
#   ros2 run spacecraft_nodes uio_node --ros-args --params-file <this file>
#   sensors                 sensor suite of /plant/measurement: six, nine or compact
#   model_inertia_kg_m2     the observer's (design) model: the controller's model inertia
#   gyro_noise_sigma_rad_s, angle_noise_sigma_rad   noise model sigma_i (Kalman gains, mu)
#   effectiveness_sigma     prior std of the per-axis control-effectiveness error eta of the
#                           robust observer (0.75 covers I_true = (1 + delta) I_nom, |delta| <= 60 %)
#   unmodelled_acceleration_sigma_rad_s2   white angular acceleration of the robust observer
#   outlier_gate_sigma      single-sample innovation gate (innovation standard deviations)
#   k_sigma, confirm_samples, clear_hold_s   the internal fault hypothesis: the detector node's
#                           parameters (mu_i = k_sigma sigma_i, consecutive samples, quiet time s)
#   known_initial_state     start from initial_state (p q r rad/s, phi theta psi rad) with std
#                           initial_state_sigma; false: fit the state to the first measurement
uio:
  ros__parameters:
    sample_time_s: 0.1
    sensors: six
    model_inertia_kg_m2:
    - 10.0
    - 12.0
    - 2.0
    gyro_noise_sigma_rad_s: 0.0008726646259971648
    angle_noise_sigma_rad: 0.00017453292519943296
    effectiveness_sigma: 0.75
    unmodelled_acceleration_sigma_rad_s2: 1.0e-05
    outlier_gate_sigma: 3.0
    k_sigma: 4.0
    confirm_samples: 2
    clear_hold_s: 2.0
    known_initial_state: true
    initial_state:
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    initial_state_sigma:
    - 1.7453292519943295e-08
    - 1.7453292519943295e-08
    - 1.7453292519943295e-08
    - 1.7453292519943295e-08
    - 1.7453292519943295e-08
    - 1.7453292519943295e-08
    use_sim_time: true
