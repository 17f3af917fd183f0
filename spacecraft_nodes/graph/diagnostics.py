"""A node's ``/diagnostics`` publisher: :class:`~spacecraft_nodes.core.diagnostics.Status` lists as
``diagnostic_msgs/DiagnosticArray``, at the cadence of :class:`~spacecraft_nodes.core.diagnostics.Cadence`.

The topic is a lockstep topic recorded in the bag (msg_schemas/topics.yaml), so the publisher is a
counted one of the node's :class:`~spacecraft_nodes.graph.lockstep.LockstepIO`; its name is
relative like every lockstep topic (``/diagnostics`` in the default namespace).

A report goes out as the CDR bytes of :func:`~spacecraft_nodes.graph.messages.diagnostic_array_cdr`,
built like the other topics' serialised forms, not as an rclpy message: rclpy leaves the alignment
padding after a string of a ``KeyValue`` undefined (whatever the buffer held), so the same report
would be recorded as different bytes from run to run (seen here: a split-host and a single-host
run of one scenario differed only there), while these have zeros there, as rosbags' serialiser
writes them (the tests compare the two).  No node process loads rosbags' type store for it (0.25 s
of CPU, at its first report).
"""
from __future__ import annotations

from typing import Callable, Sequence

from spacecraft_nodes.core.diagnostics import DIAGNOSTICS_TOPIC, Cadence, Status
from spacecraft_nodes.graph.messages import diagnostic_array_cdr

__all__ = ['DIAGNOSTICS_TOPIC', 'DiagnosticsReporter', 'diagnostic_array_cdr']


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
