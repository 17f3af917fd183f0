# Default ROS parameters of the detector node (issue 3, SI units); use it with:
#   ros2 run spacecraft_nodes detector_node --ros-args --params-file <this file>
#   k_sigma, confirm_samples, clear_hold_s   mu_i = max(k_sigma sigma_i, floor_i); alarm after
#                           confirm_samples consecutive |r| > mu; cleared after clear_hold_s (s)
#                           at or below mu.  Shared by every source, and by the UIO's hypothesis.
#   sources                 residual sources; for each name <s>: <s>_topic (a JointState residual
#                           topic listing the detector as a subscriber in the contract), <s>_sigma
#                           (fault-free residual std per channel, SI; one value = all channels),
#                           <s>_floor (absolute lower bound of mu, SI; 0 = none).  Another layer
#                           adds a source by extending sources and passing its three parameters.
detector:
  ros__parameters:
    k_sigma: 4.0
    confirm_samples: 2
    clear_hold_s: 2.0
    sources:
    - uio
    uio_topic: /uio/residual
    uio_sigma:
    - 0.0008726646259971648
    - 0.0008726646259971648
    - 0.0008726646259971648
    - 0.00017453292519943296
    - 0.00017453292519943296
    - 0.00017453292519943296
    uio_floor:
    - 0.0
    use_sim_time: true
