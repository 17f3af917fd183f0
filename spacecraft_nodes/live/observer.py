"""A read-only watcher of a running graph: one node of its own, spun in a thread of its own.

The live bridge and the demos watch the graph from the orchestrator's process (``spacecraft run
--live``, ``spacecraft demo``) or from a process of their own (``spacecraft live``).  Either way
they must never slow the lockstep down or change what it does, so an :class:`Observer`

* takes no part in the lockstep: it is no role of the topic contract, sends no acks, and the
  driver's barrier does not wait for it;
* subscribes *best effort* (volatile, a short history): a watcher that falls behind loses
  samples of the view, never holds a publisher back;
* spins its own executor in a daemon thread, so its callbacks do not share the driver's.

A framed run (``link.frame_samples`` > 1) sends its data topics packed, one message per callback
on ``<topic>/frames`` (:mod:`spacecraft_nodes.graph.frame_packing`); :func:`watch` subscribes
both names of such a topic and hands on every message as if it had come alone on the topic, so a
watcher need not know how the run is framed.

It is the ``observer`` of :func:`spacecraft_nodes.run.orchestrator.run_scenario` (``attach``,
``detach``, ``end_requested``); subclasses add their subscriptions in :meth:`subscribe`.
"""
from __future__ import annotations

import dataclasses
import threading

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from spacecraft_nodes.graph.contract import load_contract

__all__ = ['Observer', 'WATCH_QOS', 'recorded_topics', 'watch']

#: How an observer subscribes: best effort and volatile match every publisher's QoS and never
#: apply back-pressure.
WATCH_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200,
                       reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)


def recorded_topics(topics=None) -> list:
    """The contract's recorded topics (:class:`TopicSpec`), those named in ``topics`` if given."""
    wanted = None if topics is None else set(topics)
    return [t for t in load_contract().recorded() if wanted is None or t.name in wanted]


def watch(node, spec, callback, *, raw: bool = False) -> None:
    """Subscribe ``node`` to contract topic ``spec`` (best effort, :data:`WATCH_QOS`):
    ``callback(msg)`` for every message, serialised bytes with ``raw``, whether the run sends the
    topic plain or packed (module docstring)."""
    from spacecraft_nodes.graph.frame_packing import frames_name, unpacking
    from spacecraft_nodes.graph.messages import decoder

    msg_class = spec.msg_class()
    node.create_subscription(msg_class, spec.name, callback, WATCH_QOS, raw=raw)
    if not load_contract().packable(spec):
        return
    frames = unpacking(callback, None if raw else decoder(msg_class), lambda exc: node.get_logger().warning(
        f'{spec.name}: {exc}', throttle_duration_sec=5.0))
    packed = dataclasses.replace(spec, packed=True)
    node.create_subscription(packed.wire_class(), frames_name(spec.name), frames, WATCH_QOS, raw=True)


class Observer:
    """Base of the live watchers (see the module docstring)."""

    node_name = 'live_observer'

    def __init__(self):
        self.node = None
        self._executor = None
        self._thread = None
        self._stopping = threading.Event()

    # -- the observer protocol of run_scenario ------------------------------------------------
    def attach(self, context, topics=None) -> None:
        from rclpy.executors import SingleThreadedExecutor

        self._stopping.clear()
        self.node = context_node(self.node_name, context)
        self.subscribe(self.node, recorded_topics(topics))
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, name=self.node_name, daemon=True)
        self._thread.start()

    def detach(self) -> None:
        self._stopping.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        if self._executor is not None:
            self._executor.shutdown(timeout_sec=1.0)
            self._executor = None
        if self.node is not None:
            self.node.destroy_node()
            self.node = None

    def end_requested(self) -> bool:
        return False

    # -- for subclasses ------------------------------------------------------------------------
    def subscribe(self, node, topics) -> None:
        """Create the subscriptions on ``node`` for ``topics`` (recorded :class:`TopicSpec`)."""

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        while not self._stopping.is_set():
            try:
                self._executor.spin_once(timeout_sec=0.1)
            except ExternalShutdownException:
                return
            except Exception as exc:  # a bad sample must not end the view
                if self._stopping.is_set():
                    return
                self.node.get_logger().warning(f'live view: {exc}')


def context_node(name: str, context):
    import rclpy

    return rclpy.create_node(name, context=context, enable_rosout=False,
                             start_parameter_services=False)
