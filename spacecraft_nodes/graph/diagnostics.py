"""A node's ``/diagnostics`` publisher: :class:`~spacecraft_nodes.core.diagnostics.Status` lists as
``diagnostic_msgs/DiagnosticArray``, at the cadence of :class:`~spacecraft_nodes.core.diagnostics.Cadence`.

The topic is a lockstep topic recorded in the bag (msg_schemas/topics.yaml), so the publisher is a
counted one of the node's :class:`~spacecraft_nodes.graph.lockstep.LockstepIO`; its name is
relative like every lockstep topic (``/diagnostics`` in the default namespace).

A report goes out as CDR bytes written by :func:`diagnostic_array_cdr`, not as an rclpy message:
rclpy leaves the alignment padding after a string of a ``KeyValue`` undefined (whatever the buffer
held), so the same report would be recorded as different bytes from run to run (seen here: a
split-host and a single-host run of one scenario differed only there), while these have zeros
there, as rosbags' serialiser writes them and as the other topics' bytes (graph/messages.py) have
them.
"""
from __future__ import annotations

import struct
from typing import Callable, Sequence

from spacecraft_nodes.core.diagnostics import DIAGNOSTICS_TOPIC, Cadence, Status

__all__ = ['DIAGNOSTICS_TOPIC', 'DiagnosticsReporter', 'diagnostic_array_cdr']


_ENCAPSULATION = b'\x00\x01\x00\x00'      # CDR, little endian
_STAMP = struct.Struct('<iI')               # builtin_interfaces/Time: int32 sec, uint32 nanosec
_UINT32 = struct.Struct('<I')


def _align4(buf: bytearray) -> None:
    """Zero padding up to the next multiple of 4 octets of the payload (after the encapsulation)."""
    buf += bytes(-(len(buf) - len(_ENCAPSULATION)) % 4)


def _put_string(buf: bytearray, text: str) -> None:
    """A CDR ``string``: aligned uint32 length (with the NUL), the UTF-8 octets, the NUL."""
    raw = text.encode()
    _align4(buf)
    buf += _UINT32.pack(len(raw) + 1)
    buf += raw
    buf += b'\x00'


def diagnostic_array_cdr(t_ns: int, statuses: Sequence[Status]) -> bytes:
    """The CDR bytes (little endian, zero padding, a multiple of 4 octets long) of the
    ``DiagnosticArray`` of ``statuses``, stamped with the sample time ``t_ns``.

    Written here, field by field in the message's order (``std_msgs/Header``, then the sequence
    of ``DiagnosticStatus``: ``byte level``, three strings, the sequence of ``KeyValue`` string
    pairs), with the alignment and the zero padding rosbags' serialiser writes (the bytes are
    compared with its in the tests): rosbags' type store took 0.25 s of CPU to load in each node
    process, at its first report or at its start."""
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    buf = bytearray(_ENCAPSULATION)
    buf += _STAMP.pack(sec, nanosec)
    _put_string(buf, '')                        # header.frame_id
    _align4(buf)
    buf += _UINT32.pack(len(statuses))
    for st in statuses:
        buf.append(int(st.level))               # byte (octet): no alignment
        _put_string(buf, st.name)
        _put_string(buf, st.message)
        _put_string(buf, st.hardware_id)
        _align4(buf)
        buf += _UINT32.pack(len(st.values))
        for key, value in st.values:
            _put_string(buf, key)
            _put_string(buf, value)
    # zero-padded to a multiple of 4 octets, as the middleware pads an unaligned payload on some
    # of its paths (an --expose run's recorder received two more zeros than a private run's)
    _align4(buf)
    return bytes(buf)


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
