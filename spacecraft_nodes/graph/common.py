"""Node entry-point helpers shared by every executable (rclpy examples' ``main`` pattern)."""
from __future__ import annotations

import signal

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

__all__ = ['run_node', 'SPIN_TIMEOUT_S']

SPIN_TIMEOUT_S = 0.1


def run_node(factory, args=None) -> int:
    """``rclpy.init``, build the node, spin it with the EventsExecutor, end cleanly.

    SIGINT (Ctrl-C) and SIGTERM (what the orchestrator sends when it stops a graph) only set a
    flag that the spin loop reads between two ``spin_once`` calls: an exception raised by a signal
    handler inside a callback would unwind through the executor's C++ code and abort the process
    (``pybind11::error_already_set``).  ``ExternalShutdownException`` ends the loop too.
    The loop calls ``spin_once``: with rclpy 9.1.2, ``EventsExecutor.spin()`` busy-waits and
    never fires timers (measured here), while ``spin_once`` serves events and timers alike.
    """
    from rclpy.experimental import EventsExecutor

    stop = []
    previous = {sig: signal.signal(sig, lambda signum, _frame: stop.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = factory()
        executor = EventsExecutor()
        executor.add_node(node)
        while rclpy.ok() and not stop:
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.try_shutdown()
        for sig, old in previous.items():
            signal.signal(sig, old)
    return 0
