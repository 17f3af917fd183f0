"""The nodes' ends of the authenticated link (``link.security``): seal what crosses, open what arrives.

With ``link.security.enabled`` (topics in ``msg_schemas/link.yaml``):

* the **plant** publishes its sample on ``/plant/measurement`` as before and, sealed under the
  uplink SA, on ``/plant/sensor_frame``; it opens each ``/plant/command_frame`` and publishes the
  accepted command on ``/plant/torque_cmd``, which its own subscription then takes like any
  command (stale and non-finite checks, the encoding's decoder);
* the **controller** opens each ``/controller/sensor_frame`` and publishes the accepted sample on
  ``/controller/measurement`` (its own subscription and the secure estimator take it); it publishes
  every torque command on ``/controller/torque_cmd`` as before and, sealed under the downlink SA,
  on ``/controller/command_frame``;
* the **network** carries frames (:func:`frame_slot_time_ns` gives the sample time it slots by)
  and its attackers can only damage them (:func:`tamper`).

A refused frame is logged, counted by reason and published on the receiver's status topic
(``/plant/link_security``, ``/controller/link_security``).  The keys come from the run's key file
(``link.security.key_file``, written by the orchestrator or supplied by the user) and the run
nonce (``link.security.run_nonce``), see :mod:`spacecraft_nodes.core.sdls`.
"""
from __future__ import annotations

from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8MultiArray

from spacecraft_nodes.core.link_payload import (TIME_HEADER_OCTETS, PayloadError, frame_time_ns,
                                                pack_values, payload_octets, time_header, unpack_values)
from spacecraft_nodes.core.sdls import REJECTION_REASONS, FrameReceiver, FrameSender, load_key_file
from spacecraft_nodes.graph.messages import stamp_ns

__all__ = ['SecureLinkEnd', 'SealingPublisher', 'frame_message', 'frame_octets',
           'frame_slot_time_ns', 'tamper', 'STATUS_NAMES']

STATUS_NAMES = ['accepted', *REJECTION_REASONS]


def frame_message(frame: bytes) -> UInt8MultiArray:
    return UInt8MultiArray(data=frame)


def frame_octets(msg) -> bytes:
    return bytes(msg.data)


def frame_slot_time_ns(msg) -> int | None:
    """The sample time in a frame's clear header (None if the frame is too short to have one)."""
    try:
        return frame_time_ns(frame_octets(msg))
    except PayloadError:
        return None


def tamper(msg) -> UInt8MultiArray:
    """What an attacker on the link can do to a sealed sample: change its octets (here it flips
    the last bit of the data field before the MAC).  The receiver refuses the frame (bad MAC)."""
    frame = bytearray(frame_octets(msg))
    if len(frame) > 16:
        frame[-17] ^= 0x01
    return frame_message(bytes(frame))


class SecureLinkEnd:
    """One node's two ends of the link: a sender on one SA and a receiver on the other.

    Parameters
    ----------
    node : rclpy.node.Node
    io : LockstepIO of the node
    p : dict
        The node's parameters (``link.security.*`` among them, see ``scenario.LinkSecuritySpec``).
    send, receive : str
        The directions it seals and opens (``'uplink'`` sensor frames, ``'downlink'`` torque frames).
    frame_topic : str
        Where its sealed frames go.
    status_topic : str
        Where it reports refused frames.
    receive_values : int
        How many values a frame it opens carries.
    receive_topic : str
        Where its frames arrive.
    on_opened : callable(msg)
        The node's handler of an arriving frame (it calls :meth:`open`).
    """

    def __init__(self, node, io, p: dict, *, send: str, receive: str, frame_topic: str,
                 status_topic: str, receive_values: int, receive_topic: str, on_opened):
        # the topics exist whether or not the link is secured (as every layer's do), so that the
        # graph's endpoints match in both modes; frames that arrive unsecured are ignored
        self.enabled = bool(p['link.security.enabled'])
        self.node = node
        self.pub_frame = io.publisher(frame_topic)
        self.pub_status = io.publisher(status_topic)
        self.status_topic = status_topic
        self._on_opened = on_opened
        io.subscription(receive_topic, self._on_frame)
        if not self.enabled:
            return
        keys = load_key_file(p['link.security.key_file'])     # KeyFileError: one line, the node stops
        nonce = bytes.fromhex(p['link.security.run_nonce'])
        self.sender = FrameSender(keys.session(send, nonce))
        self.receiver = FrameReceiver(keys.session(receive, nonce), int(p['link.security.replay_window']),
                                      max_payload_octets=payload_octets(receive_values),
                                      primary_header_octets=TIME_HEADER_OCTETS)
        self.receive_values = receive_values

    def _on_frame(self, msg) -> None:
        if self.enabled:
            self._on_opened(msg)

    @property
    def counters(self):
        return self.receiver.counters

    def seal(self, t_ns: int, values) -> None:
        """Publish ``values`` sampled at ``t_ns`` as a sealed frame."""
        self.pub_frame.publish(frame_message(self.sender.seal(pack_values(values), time_header(t_ns))))

    def open(self, msg, now_ns: int):
        """``(t_ns, values)`` of an accepted frame, else None (refusal logged, counted, published
        stamped ``now_ns``)."""
        result = self.receiver.open(frame_octets(msg))
        if result.accepted:
            try:
                return frame_time_ns(result.primary_header), unpack_values(result.payload, self.receive_values)
            except PayloadError as exc:   # authentic but of the wrong size: a sender's bug
                self.receiver.counters.accepted -= 1
                self.receiver.counters.malformed += 1
                self.node.get_logger().error(f'authentic frame refused: {exc}')
        else:
            self.node.get_logger().warning(
                f'refused a frame ({result.reason}, sequence number {result.sequence_number}); '
                f'refused so far: {self.receiver.counters.rejected}', throttle_duration_sec=2.0)
        counts = self.receiver.counters.as_dict()
        status = JointState(name=STATUS_NAMES, position=[float(counts[n]) for n in STATUS_NAMES])
        status.header.stamp.sec, status.header.stamp.nanosec = divmod(max(int(now_ns), 0), 1_000_000_000)
        self.pub_status.publish(status)
        return None


class SealingPublisher:
    """A publisher that also seals each message it publishes onto the link (same interface)."""

    def __init__(self, publisher, end: SecureLinkEnd, values_of):
        self._pub, self._end, self._values_of = publisher, end, values_of

    def publish(self, msg) -> None:
        self._pub.publish(msg)
        self._end.seal(stamp_ns(msg.header.stamp), self._values_of(msg))

    def get_subscription_count(self) -> int:
        return self._pub.get_subscription_count()
