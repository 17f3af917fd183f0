# Default ROS parameters of the encoding detector node (issue 5).  mu > 0 fixes the threshold
# (residual units); mu = 0 calibrates it: mu = max(mu_factor * floor, mu_min), floor = the largest
# residual in [calibration_start_s, calibration_start_s + calibration_window_s) (s).
# Use with: ros2 run spacecraft_nodes encoding_detector_node --ros-args --params-file <this file>
encoding_detector:
  ros__parameters:
    mu: 0.0
    mu_factor: 1000.0
    mu_min: 1.0e-10
    calibration_start_s: 2.0
    calibration_window_s: 0.5
    use_sim_time: true
