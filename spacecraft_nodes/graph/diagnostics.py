"""A node's ``/diagnostics`` publisher: :class:`~spacecraft_nodes.core.diagnostics.Status` lists as
``diagnostic_msgs/DiagnosticArray``, at the cadence of :class:`~spacecraft_nodes.core.diagnostics.Cadence`.

The topic is a lockstep topic recorded in the bag (msg_schemas/topics.yaml), so the publisher is a
counted one of the node's :class:`~spacecraft_nodes.graph.lockstep.LockstepIO`; its name is
relative like every lockstep topic (``/diagnostics`` in the default namespace).

A report goes out as CDR bytes serialised by rosbags (:func:`diagnostic_array_cdr`), not as an
rclpy message: rclpy leaves the alignment padding after a string of a ``KeyValue`` undefined
(whatever the buffer held), so the same report would be recorded as different bytes from run to
run (seen here: a split-host and a single-host run of one scenario differed only there), while
rosbags writes zeros, as the other topics' bytes (graph/messages.py) have them.
"""
from __future__ import annotations

from typing import Callable, Sequence

from rosbags.typesys import Stores, get_typestore

from spacecraft_nodes.core.diagnostics import DIAGNOSTICS_TOPIC, Cadence, Status

__all__ = ['DIAGNOSTICS_TOPIC', 'DiagnosticsReporter', 'diagnostic_array_cdr']


#: rosbags' type store of the wheels' distribution.  Loaded with this module, not at a node's
#: first report: its import (about 0.25 s of CPU) then falls in the node's start-up instead of
#: inside a tick, and the orchestrator, which imports the node modules before it forks the node
#: processes (run/forkserver.py), loads it once for all of them.
_TYPESTORE = get_typestore(Stores.ROS2_KILTED)


def diagnostic_array_cdr(t_ns: int, statuses: Sequence[Status]) -> bytes:
    """The CDR bytes (little endian, zero padding, a multiple of 4 octets long) of the
    ``DiagnosticArray`` of ``statuses``, stamped with the sample time ``t_ns``."""
    ts = _TYPESTORE
    types = ts.types
    time_cls, header_cls = types['builtin_interfaces/msg/Time'], types['std_msgs/msg/Header']
    status_cls, kv_cls = types['diagnostic_msgs/msg/DiagnosticStatus'], types['diagnostic_msgs/msg/KeyValue']
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    msg = types['diagnostic_msgs/msg/DiagnosticArray'](
        header=header_cls(stamp=time_cls(sec=sec, nanosec=nanosec), frame_id=''),
        status=[status_cls(level=int(s.level), name=s.name, message=s.message, hardware_id=s.hardware_id,
                           values=[kv_cls(key=k, value=v) for k, v in s.values])
                for s in statuses])
    data = bytes(ts.serialize_cdr(msg, 'diagnostic_msgs/msg/DiagnosticArray'))
    # zero-padded to a multiple of 4 octets, as the middleware pads an unaligned payload on some
    # of its paths (an --expose run's recorder received two more zeros than a private run's)
    return data + bytes(-len(data) % 4)


diagnostic_array_cdr(0, ())   # rosbags compiles a type's serialiser at its first use: here, once


class DiagnosticsReporter:
    """Publishes a node's statuses on ``/diagnostics`` when :class:`Cadence` says they are due."""

    def __init__(self, io, cadence: Cadence | None = None):
        self._pub = io.publisher(DIAGNOSTICS_TOPIC)
        self.cadence = cadence or Cadence()

    def report(self, t_ns: int, key, statuses: Callable[[], Sequence[Status]]) -> bool:
        """Publish ``statuses()`` (every status the node owns) if the cadence says a report is due
        for the node's state ``key`` at ``t_ns`` (:class:`~spacecraft_nodes.core.diagnostics.Cadence`);
        True if published."""
        if not self.cadence.due(t_ns, key):
            return False
        self._pub.publish(diagnostic_array_cdr(t_ns, statuses()))
        return True
