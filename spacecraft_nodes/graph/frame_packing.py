"""A framed link's messages on the wire: per topic, one DDS message for all a callback publishes.

With ``link.frame_samples`` ``F > 1`` (:mod:`spacecraft_nodes.core.link`, "Frames") one lockstep
tick carries the ``F`` samples of a radio frame, and every node answers them in one callback: the
plant publishes ``F`` measurements on ``/clock``, the network forwards ``F`` of them, the
controller answers with ``F`` torque commands.  Sent one ROS message per sample, each costs a
publication, a delivery to every subscriber (the recorder included) and a lockstep ack, so a frame
costs ``F`` times a sample and framing would save only the ticks' round trips.

So in a framed run (contract flag :data:`FRAMED_FLAG`) the messages one callback publishes on a
data topic travel as **one** ``std_msgs/msg/UInt8MultiArray`` on the topic's *frames* name,
``<topic>`` + :data:`FRAMES_SUFFIX` (``/plant/measurement/frames``).  Its ``data`` holds the
messages' serialised forms (CDR, each as its publisher would have sent it alone), each preceded by
its length::

    data = len(m_1) | m_1 | len(m_2) | m_2 | ...      (len: uint32, little-endian)

and ``layout`` is empty.  The receivers (:class:`~spacecraft_nodes.graph.lockstep.LockstepIO`, so
every node and the recorder, and the live view) unpack it and take each message in publish order
as if it had arrived alone: node code is the same framed or not, and the bag holds the messages
themselves, under the topic's own name and type, exactly as an unpacked run would.  The lockstep
counts the packed messages.  Which topics are packed: :meth:`~spacecraft_nodes.graph.contract.
Contract.resolved` (every lockstep data topic that only the graph's nodes publish, so not
``/clock``, the driver's events and commands, or the global ``/diagnostics``).

The packing is byte work, tested on its own (rclpy's deserialiser reads the same bytes, checked
in the tests); rclpy is imported only to read another encoding.
"""
from __future__ import annotations

import struct

__all__ = ['FRAMED_FLAG', 'FRAMES_SUFFIX', 'FRAMES_TYPE', 'PackingError', 'pack', 'unpack', 'unpacking',
           'frames_name']

#: The contract flag of a framed run: true when the scenario's ``link.frame_samples`` > 1.
FRAMED_FLAG = 'link.framed'
#: Appended to a packed topic's name: its frames travel on ``<topic>/frames``.
FRAMES_SUFFIX = '/frames'
#: The interface type of the frames topics.
FRAMES_TYPE = 'std_msgs/msg/UInt8MultiArray'

_CDR_LE = b'\x00\x01\x00\x00'
_LENGTH = struct.Struct('<I')
# encapsulation header, then MultiArrayLayout {dim[] (count 0), data_offset 0}
_HEADER = _CDR_LE + _LENGTH.pack(0) + _LENGTH.pack(0)


class PackingError(ValueError):
    """A frames message whose lengths do not add up (or not a ``UInt8MultiArray``)."""


def frames_name(name: str) -> str:
    """The name a packed topic's frames travel on (module docstring)."""
    return name + FRAMES_SUFFIX


def pack(messages) -> bytes:
    """The serialised ``UInt8MultiArray`` carrying the serialised ``messages`` (bytes each)."""
    parts = []
    for m in messages:
        parts.append(_LENGTH.pack(len(m)))
        parts.append(m)
    payload = b''.join(parts)
    return b''.join((_HEADER, _LENGTH.pack(len(payload)), payload))


def _payload(raw) -> memoryview:
    view = memoryview(raw)
    if bytes(view[:4]) == _CDR_LE and bytes(view[4:12]) == _HEADER[4:] and len(view) >= 16:
        (n,) = _LENGTH.unpack_from(view, 12)
        if 16 + n > len(view):
            raise PackingError(f'frames message: data of {n} octets announced, {len(view) - 16} present')
        return view[16:16 + n]
    # another encoding (big-endian CDR) or a non-empty layout: rclpy reads it
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import UInt8MultiArray

    try:
        return memoryview(bytes(deserialize_message(bytes(view), UInt8MultiArray).data))
    except Exception as exc:
        raise PackingError(f'not a std_msgs/UInt8MultiArray: {exc}') from None


def unpack(raw) -> list[bytes]:
    """The serialised messages a frames message carries, in publish order."""
    data = _payload(raw)
    out, at, end = [], 0, len(data)
    while at < end:
        if at + 4 > end:
            raise PackingError(f'frames message: {end - at} stray octets after message {len(out)}')
        (n,) = _LENGTH.unpack_from(data, at)
        at += 4
        if at + n > end:
            raise PackingError(f'frames message: message {len(out)} of {n} octets overruns the data '
                               f'({end - at} left)')
        out.append(bytes(data[at:at + n]))
        at += n
    return out


def unpacking(callback, decode=None, on_error=None):
    """A callback for frames messages: ``callback(m)`` for each message one carries, in publish
    order (``decode(m)`` of its serialised bytes, or the bytes when None, e.g.
    :func:`spacecraft_nodes.graph.messages.decoder`); a frames message that does not unpack goes
    to ``on_error(exc)`` (a :class:`PackingError`) and is dropped, and so does each carried
    message that does not decode."""
    def unpacked(raw):
        try:
            messages = unpack(raw)
        except PackingError as exc:
            if on_error is not None:
                on_error(exc)
            return
        for i, m in enumerate(messages):
            if decode is not None:
                try:
                    m = decode(m)
                except Exception as exc:   # noqa: BLE001 - bytes from the wire, any decoder
                    if on_error is not None:
                        on_error(PackingError(f'message {i} of the frame does not decode: {exc}'))
                    continue
            callback(m)
    return unpacked
