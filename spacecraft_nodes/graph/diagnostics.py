"""A node's ``/diagnostics`` publisher: :class:`~spacecraft_nodes.core.diagnostics.Status` lists as
``diagnostic_msgs/DiagnosticArray``, at the cadence of :class:`~spacecraft_nodes.core.diagnostics.Cadence`.

The topic is a lockstep topic recorded in the bag (msg_schemas/topics.yaml), so the publisher is a
counted one of the node's :class:`~spacecraft_nodes.graph.lockstep.LockstepIO`.  Its name is
absolute (``/diagnostics``, the ROS convention for the aggregated status topic that generic tools
read), also for a node started in a namespace.
"""
from __future__ import annotations

from typing import Callable, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from spacecraft_nodes.core.diagnostics import DIAGNOSTICS_TOPIC, Cadence, Status
from spacecraft_nodes.graph.messages import to_time

__all__ = ['DIAGNOSTICS_TOPIC', 'DiagnosticsReporter', 'diagnostic_array']


def diagnostic_array(t_ns: int, statuses: Sequence[Status]) -> DiagnosticArray:
    """The message of ``statuses``, stamped with the sample time ``t_ns``."""
    msg = DiagnosticArray(status=[
        DiagnosticStatus(level=bytes([s.level]), name=s.name, message=s.message, hardware_id=s.hardware_id,
                         values=[KeyValue(key=k, value=v) for k, v in s.values])
        for s in statuses])
    msg.header.stamp = to_time(t_ns)
    return msg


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
        self._pub.publish(diagnostic_array(t_ns, statuses()))
        return True
