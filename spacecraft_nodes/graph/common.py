"""Node entry-point helpers shared by every executable (rclpy examples' ``main`` pattern)."""
from __future__ import annotations

import inspect
import os
import signal

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

__all__ = ['run_node', 'graph_executor', 'prepare_log_calls', 'spin_period', 'timer_callback', 'SPIN_TIMEOUT_S']

SPIN_TIMEOUT_S = 0.1

_NO_ARGUMENTS = inspect.Signature()


def timer_callback(callback):
    """``callback`` (called without arguments) as a timer callback whose signature is known at once.

    rclpy's executors look up a timer callback's signature (``inspect.signature``) at *every*
    firing, to pass a ``TimerInfo`` to a callback that asks for one: about 30 us for a bound
    method, 3 us for a function that carries its ``__signature__`` (measured here).  The graph's
    hot timers (the driver's wake-ups, a few per tick) fire often enough for that to count.
    """
    def call():
        callback()
    call.__signature__ = _NO_ARGUMENTS
    return call


def prepare_log_calls() -> None:
    """Let the first log call of this process cost what the next ones cost.

    rclpy's logger finds the caller of every call with ``inspect.getframeinfo``, whose first
    lookup in a process maps the file of every module loaded (``inspect.getmodule``: 15-50 ms
    with the graph's modules, measured here).  The orchestrator does it once before its first
    tick, and before it forks the node processes, which inherit the map: the first scheduled
    event's log line is then not a pause inside a tick."""
    inspect.getframeinfo(inspect.currentframe())


def spin_period(executor, timeout_s: float, until: Future | None = None) -> None:
    """Serve the executor's events and timers for ``timeout_s``, or until the future ``until`` is
    done: one call into the executor for all the events of the period
    (``spin_until_future_complete``), where ``spin_once`` comes back to Python after each event,
    and the EventsExecutor's ``spin_once`` then asks the context whether it is still ok (a Python
    call with a lock): a few microseconds an event, several events a tick (measured here)."""
    executor.spin_until_future_complete(Future(executor=executor) if until is None else until,
                                        timeout_sec=timeout_s)


def graph_executor(context=None, *, checks_publishers: bool | None = None):
    """The executor of a graph process: the ``EventsExecutor`` (fastest), or the
    ``SingleThreadedExecutor`` when the run admits only its own publishers (a run secret is set,
    see :mod:`spacecraft_nodes.graph.trust`): that check needs each message's publisher GID
    (``message_info``), which the EventsExecutor of rclpy 9.1.2 cannot deliver (its callbacks with
    message info fail with ``SystemError``, measured here)."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor

    from spacecraft_nodes.graph.trust import RUN_SECRET_ENV

    if checks_publishers is None:
        checks_publishers = bool(os.environ.get(RUN_SECRET_ENV))
    kwargs = {} if context is None else {'context': context}
    return SingleThreadedExecutor(**kwargs) if checks_publishers else EventsExecutor(**kwargs)


def run_node(factory, args=None) -> int:
    """``rclpy.init``, build the node, spin it with :func:`graph_executor`, end cleanly.

    SIGINT (Ctrl-C) and SIGTERM (what the orchestrator sends when it stops a graph) only set a
    flag that the spin loop reads between two spin periods of ``SPIN_TIMEOUT_S``
    (:func:`spin_period`; an exception raised by a signal handler inside a callback would unwind
    through the executor's C++ code and abort the process, ``pybind11::error_already_set``); a
    no-op timer of that period gives the executor an event to return on when a stopped graph
    sends none (a node waiting in the EventsExecutor's ``spin_once`` after a second Ctrl-C was
    seen never to return, measured here).  The handlers stay in
    place until the process exits: a terminal's Ctrl-C reaches every process of the run, and the
    orchestrator's own SIGINT/SIGTERM then arrives while the node tears down, where Python's
    default handler would raise ``KeyboardInterrupt`` inside rclpy's teardown.
    ``ExternalShutdownException`` ends the loop too.
    The loop spins in periods: with rclpy 9.1.2, ``EventsExecutor.spin()`` busy-waits and never
    fires timers (measured here), while ``spin_until_future_complete`` serves events and timers
    alike, and returns at its timeout.
    """
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = executor = None
    try:
        node = factory()
        node.create_timer(SPIN_TIMEOUT_S, timer_callback(lambda: None))
        executor = graph_executor()
        executor.add_node(node)
        while rclpy.ok() and not stop:
            spin_period(executor, SPIN_TIMEOUT_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
