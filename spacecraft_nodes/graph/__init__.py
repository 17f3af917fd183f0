"""rclpy nodes: thin shells that translate topics to calls of :mod:`spacecraft_nodes.core`."""
