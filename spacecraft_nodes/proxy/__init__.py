"""The radio link and the attacker as a proxy in anyone's ROS 2 graph (``spacecraft link --proxy``)."""
