"""Node entry-point helpers shared by every executable (rclpy examples' ``main`` pattern)."""
from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException

__all__ = ['run_node', 'SPIN_TIMEOUT_S']

SPIN_TIMEOUT_S = 0.1


def run_node(factory, args=None) -> int:
    """``rclpy.init``, build the node, spin it with the EventsExecutor, end cleanly.

    ``KeyboardInterrupt`` (Ctrl-C) and ``ExternalShutdownException`` are the normal ways to end.
    The loop calls ``spin_once``: with rclpy 9.1.2, ``EventsExecutor.spin()`` busy-waits and
    never fires timers (measured here), while ``spin_once`` serves events and timers alike.
    """
    from rclpy.experimental import EventsExecutor

    rclpy.init(args=args)
    node = None
    try:
        node = factory()
        executor = EventsExecutor()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.try_shutdown()
    return 0
