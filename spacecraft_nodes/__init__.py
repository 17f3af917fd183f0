"""spacecraft_nodes: a ROS 2 testbed for a spacecraft attitude loop over an emulated radio link.

Layers (see README): ``core`` (numpy/scipy mathematics, no rclpy) -> ``nodes`` (thin rclpy
shells) -> ``orchestrator`` (processes, lockstep clock, recorder) -> ``analysis``.
"""

__version__ = '0.1.0'
