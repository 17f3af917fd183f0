"""Lockstep plumbing shared by the graph's nodes: contract-checked, counted topics and acks.

The simulation advances one tick at a time.  Each node counts every message it publishes and
receives on lockstep topics and, after every callback, sends its cumulative counts to the driver
(an *ack*, below how).  The driver (:mod:`spacecraft_nodes.run.sim_driver`) publishes the next ``/clock`` only
when, for every lockstep topic, every subscriber has received as many messages as were published:
the graph is then quiescent, whatever the link dropped, delayed or duplicated.  Because a node
acks only after its callback's own publications, a message still in flight always shows as an
unmatched count, so the rule never advances early.

Why an ack after *every* callback, not one per node and tick: a node cannot know which of its
callbacks is its last of the tick (a dropped, delayed or duplicated sample, a stale sample the
controller ignores, a hook that publishes nothing end a node's tick early), and a skipped ack
leaves the driver with counts that are too old to tell "still working" from "done".  Fewer acks
would need either that knowledge or the counts carried on the data messages, which would change
every recorded message.

How an ack travels, always with the same counts at the same point:

* in the driver's own process (an in-process graph) the orchestrator sets
  :attr:`LockstepIO.ack_sink` and the ack is handed over by a call;
* from a node process the orchestrator started, over the socket it inherited
  (:mod:`spacecraft_nodes.graph.ack_channel`, environment variable ``SPACECRAFT_ACK_FD``): one
  datagram write instead of a DDS publication (a JSON text, its serialisation and a DDS write
  after every callback), and an ack no other participant can forge, since the socket, not the
  message, names the role (the driver then ignores ``/sim/ack`` for that role);
* otherwise (a node started by hand, or on another host) on ``/sim/ack`` over DDS.

The recorder of the driver's process takes what that process's publishers send (the driver's
topics; in an in-process graph every lockstep topic) by a call at publication
(:meth:`LockstepIO.record_by_call`), not as a DDS subscriber: the same bytes, counted the same
way, without a delivery and a callback per message.  A node process with an ack channel sends
what it publishes on the topics the orchestrator names (``SPACECRAFT_RECORD_TOPICS``) with its
next ack, on the channel, so each of its publications has one DDS reader, the node it is for.

The driver parses the last two strictly (:func:`~spacecraft_nodes.graph.ack.parse_ack`,
:class:`~spacecraft_nodes.graph.ack_channel.AckDecoder`); the channel acks that reached it
together are taken at once and the barrier tested once, which changes nothing (each ack
replaces its role's counts by newer cumulative ones).

Before the first tick each node repeats a readiness ack (wall-clock timer) once all its
publishers and subscriptions have matched the peers the contract promises (and, acking over DDS,
the driver's ``/sim/ack`` subscription).

Only the run's own participants count: every subscription drops a message whose publisher has not
proven (on ``/sim/roster``, :mod:`spacecraft_nodes.graph.roster_io`) one of the roles the contract
lets publish the topic, before it is counted, acknowledged or handed to the node; peers are counted
the same way for readiness.  Topics open to any publisher (role ``commander``) are exempt.
The contract is resolved for the scenario flags of the run (parameter ``contract_flags``,
comma-separated, e.g. ``link.security.enabled``).

Framed link (contract flag ``link.framed``): what a node publishes on a packed topic during one
counted callback goes out as one frames message at the callback's end, before its ack; a frames
message received is unpacked and each message handed to the callback in publish order
(:mod:`spacecraft_nodes.graph.frame_packing`).  The counts are of the DDS messages, packed ones
included, on both sides.  A publication outside a counted callback (a timer's) goes out at once.

A lockstep topic that no role of the graph reads over DDS (each of its subscribers takes it by
a call, or none runs: a plant's true state in an in-process graph) goes out on DDS only while a
reader outside the graph is matched (a watcher, a live view: the publisher's matched events): a
DDS write that reaches no one costs as much as one that does.  Its counts and its recording are
the same either way.

Endpoints are created with the contract's relative names (:attr:`TopicSpec.ros_name`), so they live
in the node's namespace; the counts and acks keep the contract's spelling, which is the same for
every node of one namespace.
"""
from __future__ import annotations

import os

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks
from std_msgs.msg import String

from spacecraft_nodes.graph.ack import Ack, encode_ack
from spacecraft_nodes.graph.ack_channel import (ACK_FD_ENV, RECORD_TOPICS_ENV, record_topics_from_environment,
                                                sender_from_environment)
from spacecraft_nodes.graph.contract import ContractError, load_contract
from spacecraft_nodes.graph.frame_packing import pack, unpacking
from spacecraft_nodes.graph.messages import READERS, decoder, message_cdr, wire_form
from spacecraft_nodes.graph.roster_io import RosterIO

__all__ = ['LockstepIO', 'READY_PERIOD_S', 'OPEN_ROLES']

#: Publisher roles that stand for anyone: their topics admit every publisher.
OPEN_ROLES = frozenset({'commander'})

READY_PERIOD_S = 0.05
READY_WARN_S = 5.0


def _octets(msg) -> bytes:
    """A message as serialised bytes (what a publisher sends)."""
    if type(msg) is bytes:
        return msg
    return bytes(msg) if isinstance(msg, (bytearray, memoryview)) else message_cdr(msg)


def _padded(data: bytes) -> bytes:
    """Serialised bytes as a subscriber in another process receives them: with zero octets up to
    a multiple of 4, as Fast DDS pads a payload it sends between processes (a ``std_msgs/String``
    of 5 characters: 14 octets published, 16 received; within one process it delivers the 14)."""
    pad = -len(data) % 4
    return data + bytes(pad) if pad else data


class _CountingPublisher:
    __slots__ = ('_pub', '_io', 'topic', 'record', 'outside_only', 'readers')

    def __init__(self, pub, io, topic):
        self._pub, self._io, self.topic = pub, io, topic
        self.record = None   # record(topic, messages): the recorder of this process (record by call)
        # no role of the graph reads this topic over DDS: sent only while ``readers`` (matched
        # readers, from the publisher's matched events) is not 0 (module docstring)
        self.outside_only = False
        self.readers = 0

    def on_matched(self, info) -> None:
        self.readers = info.current_count

    def publish(self, msg) -> None:
        if self.readers or not self.outside_only:
            self._pub.publish(wire_form(msg))
        self._io.pub_counts[self.topic] += 1
        if self.record is not None:
            self.record(self.topic, (_octets(msg),))

    def get_subscription_count(self) -> int:
        return self._pub.get_subscription_count()


class _PackingPublisher(_CountingPublisher):
    """A packed topic's publisher: collects one callback's messages (serialised), sent as one
    frames message by :meth:`LockstepIO.send_frames` (module docstring)."""
    __slots__ = ('_pending',)

    def __init__(self, pub, io, topic):
        super().__init__(pub, io, topic)
        self._pending: list[bytes] = []

    def publish(self, msg) -> None:
        if not self._pending:
            self._io._unsent.append(self)
        self._pending.append(_octets(msg))
        if not self._io._in_callback:
            self._io.send_frames()

    def send(self) -> None:
        pending, self._pending = self._pending, []
        if self.readers or not self.outside_only:
            self._pub.publish(pack(pending))
        self._io.pub_counts[self.topic] += 1
        if self.record is not None:
            self.record(self.topic, pending)


class LockstepIO:
    """Creates a node's contract topics and keeps its lockstep accounting.

    Parameters
    ----------
    node : rclpy.node.Node
    role : str
        The node's role in the contract (``plant``, ``network``, ``controller``, ...).
    """

    def __init__(self, node, role: str, *, acks: bool = True, secret: bytes | None = None):
        self.node = node
        self.role = role
        if node.has_parameter('contract_flags'):
            flags = node.get_parameter('contract_flags').value
        else:
            flags = node.declare_parameter('contract_flags', '').value
        self.flags = [f for f in str(flags).split(',') if f]
        self.contract = load_contract().resolved(self.flags)
        if role not in self.contract.roles:
            raise ContractError(f'role {role!r} is not in the contract')
        if node.has_parameter('graph_roles'):
            roles = node.get_parameter('graph_roles').value
        else:
            roles = node.declare_parameter('graph_roles', self.contract.graph_roles()).value
        # the roles running in this graph: only their endpoints are waited for
        self.active_roles = set(roles) | {'sim_driver', 'recorder'}
        self.pub_counts: dict[str, int] = {}
        self.sub_counts: dict[str, int] = {}
        self._pubs: dict[str, _CountingPublisher] = {}
        self._subs: dict[str, object] = {}
        self.started = False
        self.on_received = None  # optional hook called after each counted callback
        self._in_callback = False
        self._unsent: list[_PackingPublisher] = []   # packed publishers holding messages
        self._acks = acks
        # ack_sink(ack): the driver's, when it runs in this process (module docstring); the ack
        # holds this node's counts themselves, not a copy: the driver reads them in this thread
        self.ack_sink = None
        self._live_ack = Ack(role, True, self.pub_counts, self.sub_counts)
        # the recorder of this process and the topics it takes by call (record_by_call)
        self._record_sink = None
        self.recorded_by_call: frozenset[str] = frozenset()
        self._waited = 0
        self.roster = RosterIO(node, [role], self.contract, secret)
        self.strangers: dict[str, int] = {}   # messages refused per topic (publisher not of this run)
        # the ack channel the orchestrator handed this process, else acks over DDS (module docstring)
        handed = os.environ.get(ACK_FD_ENV)
        self.ack_channel = sender_from_environment(role) if acks else None
        if acks and handed and self.ack_channel is None:
            node.get_logger().warning(f'{ACK_FD_ENV}={handed} is not an ack socket of role {role!r}: '
                                      'acking on /sim/ack')
        if self.ack_channel is not None:   # the recorder takes these from the channel, not DDS
            self.record_by_call(self._record_on_channel, record_topics_from_environment())
            os.environ.pop(RECORD_TOPICS_ENV, None)
        self._ack_pub = None
        if acks and self.ack_channel is None:
            ack = self.contract.topic('/sim/ack')
            self._ack_pub = node.create_publisher(String, ack.ros_name, ack.qos.profile())
            self._ack_msg = String()
        if acks:
            self._ready_timer = node.create_timer(READY_PERIOD_S, self._ready_tick,
                                                  clock=Clock(clock_type=ClockType.STEADY_TIME))

    # -- topics ---------------------------------------------------------------------------
    def publisher(self, topic: str, *, as_replayer: bool = False) -> _CountingPublisher:
        """A counted publisher of a contract topic.  ``as_replayer`` (the driver in replay mode)
        may publish any recorded lockstep topic, in place of its absent publisher."""
        spec = self.contract.topic(topic)
        allowed = spec.record and spec.lockstep if as_replayer else self.role in spec.publishers
        if not allowed:
            raise ContractError(f'the contract does not let role {self.role!r} publish {topic}')
        counting = (_PackingPublisher if spec.packed else _CountingPublisher)(None, self, topic)
        counting._pub = self.node.create_publisher(
            spec.wire_class(), spec.wire_name, spec.qos.profile(),
            event_callbacks=PublisherEventCallbacks(matched=counting.on_matched))
        self.pub_counts[topic] = 0
        self._pubs[topic] = counting
        if topic in self.recorded_by_call:
            counting.record = self._record_sink
        counting.outside_only = self._outside_only(topic)
        return counting

    def _outside_only(self, topic: str) -> bool:
        """No role of the graph reads the lockstep topic over DDS, and a reader that joins late
        expects nothing published before it (volatile): see the module docstring."""
        spec = self.contract.topic(topic)
        return spec.lockstep and spec.qos.durability == 'volatile' and not self._expected_subscribers(topic)

    def record_by_call(self, sink, topics) -> None:
        """Hand what this node publishes on ``topics`` to ``sink(topic, messages)`` as well
        (:meth:`spacecraft_nodes.run.recorder.Recorder.take`, the recorder of this process, which
        then does not subscribe to them): the serialised messages of one publication (a frames
        message's, in a framed run), counted by the recorder as one message received.  The
        publication itself still goes out on DDS, to the other subscribers and any watcher."""
        self._record_sink = sink
        self.recorded_by_call = frozenset(topics)
        for topic, pub in self._pubs.items():
            pub.record = sink if topic in self.recorded_by_call else None
            pub.outside_only = self._outside_only(topic)

    def _record_on_channel(self, topic: str, messages) -> None:
        """The record-by-call sink of a node process with an ack channel: the messages go with
        its next ack (:mod:`~spacecraft_nodes.graph.ack_channel`), as the recorder would have
        received them over DDS (:func:`_padded`); a publication outside a counted callback is
        acked (and so sent) at once."""
        if type(self._pubs[topic]) is _CountingPublisher:   # (a frames message's are not padded)
            messages = [_padded(m) for m in messages]
        self.ack_channel.record(topic, messages)
        if not self._in_callback:
            self.ack(ready=self.started)

    def send_frames(self) -> None:
        """Send what the packed publishers hold, one frames message each (module docstring)."""
        unsent, self._unsent = self._unsent, []
        for pub in unsent:
            pub.send()

    def subscription(self, topic: str, callback, *, raw: bool = False, on_stranger=None):
        """A counted subscription; ``on_stranger(msg)``, if given, hears the messages dropped
        because their publisher is not part of the run (they are never counted)."""
        spec = self.contract.topic(topic)
        if self.role not in spec.barrier_subscribers:
            raise ContractError(f'the contract does not let role {self.role!r} subscribe {topic}')
        self.sub_counts[topic] = 0
        publishers = frozenset(spec.publishers)
        check = self.roster.enabled and not (publishers & OPEN_ROLES)

        decode = None if raw else decoder(spec.msg_class())
        if spec.packed:   # each message of a frames message, as if it had come alone
            def dropped(exc, _topic=topic):
                self.node.get_logger().error(f'{_topic}: dropped a frames message: {exc}',
                                             throttle_duration_sec=5.0)
            callback = unpacking(callback, decode, dropped)
        elif decode in READERS.values():   # read from the bytes (a view, messages.READERS)
            callback, raw = self._reading(topic, callback, decode), True

        def counted(msg, _topic=topic, _cb=callback):
            self.sub_counts[_topic] += 1
            self.started = True
            self._in_callback = True
            try:
                _cb(msg)
            finally:
                if self._unsent:
                    self.send_frames()
                self._in_callback = False
                if self._acks:
                    self.ack()
                if self.on_received is not None:
                    self.on_received()

        def checked(msg, info, _topic=topic):
            # (a callback with message info only where needed: the EventsExecutor cannot call one)
            if not self.roster.admits(publishers, info):
                self.strangers[_topic] = self.strangers.get(_topic, 0) + 1
                self.node.get_logger().warning(
                    f'{_topic}: ignored a message from a publisher that is not part of this run '
                    f'({sum(self.strangers.values())} so far)', throttle_duration_sec=5.0)
                if on_stranger is not None:
                    on_stranger(msg)
                return
            counted(msg)

        sub = self.node.create_subscription(spec.wire_class(), spec.wire_name, checked if check else counted,
                                            spec.qos.profile(),
                                            raw=raw or spec.packed)
        self._subs[topic] = sub
        return sub

    def _reading(self, topic: str, callback, decode):
        """``callback`` of the view ``decode`` reads from a raw message; bytes that are not one
        are logged and dropped (still counted: the message arrived)."""
        def read(raw):
            try:
                msg = decode(raw)
            except ValueError as exc:
                self.node.get_logger().error(f'{topic}: dropped a message: {exc}',
                                             throttle_duration_sec=5.0)
                return
            callback(msg)
        return read

    # -- acks -----------------------------------------------------------------------------
    def _expected_subscribers(self, topic: str) -> int:
        by_call = topic in self.recorded_by_call   # the recorder takes it by call, not on DDS
        return sum(r in self.active_roles and not (by_call and r == 'recorder')
                   for r in self.contract.topic(topic).barrier_subscribers)

    def _expected_publishers(self, topic: str) -> int:
        return sum(r in self.active_roles for r in self.contract.topic(topic).publishers)

    def _peers(self, topic: str, kind: str) -> int:
        """Matched peers of ``kind`` ('subscribers'/'publishers') on ``topic`` that belong to the run
        (all of them without a roster): a stranger's endpoint must not make a node look ready."""
        if kind == 'subscribers':
            count, infos = self._pubs[topic].get_subscription_count, self.node.get_subscriptions_info_by_topic
            roles = self.contract.topic(topic).barrier_subscribers
        else:
            count, infos = self._subs[topic].get_publisher_count, self.node.get_publishers_info_by_topic
            roles = self.contract.topic(topic).publishers
        if not self.roster.enabled or set(roles) & OPEN_ROLES:
            return count()
        return sum(self.roster.roster.admits(bytes(i.endpoint_gid), roles)
                   for i in infos(self.contract.topic(topic).wire_name))

    def ready(self) -> bool:
        """All publishers and subscriptions matched the running peers the contract promises."""
        return not self.unmatched() and not (self._ack_pub is not None and self._ack_pub.get_subscription_count() < 1)

    def unmatched(self) -> list[str]:
        """Human-readable list of the endpoints still waiting for peers."""
        out = [f'/sim/roster: no proof yet from {r}'
               for r in self.roster.missing(self.active_roles & set(self.contract.roles))]
        for topic in self._pubs:
            want, got = self._expected_subscribers(topic), self._peers(topic, 'subscribers')
            if got < want:
                out.append(f'{topic}: {got}/{want} subscribers')
        for topic in self._subs:
            want, got = self._expected_publishers(topic), self._peers(topic, 'publishers')
            if got < want:
                out.append(f'{topic}: {got}/{want} publishers')
        return out

    def ack(self, ready: bool = True) -> None:
        if self.ack_sink is not None:   # the live counts, as the driver's own (barrier.py)
            self.ack_sink(self._live_ack if ready else Ack(self.role, False, self.pub_counts, self.sub_counts))
            return
        if self.ack_channel is not None:
            self.ack_channel.send(ready, self.pub_counts, self.sub_counts)
            return
        self._ack_msg.data = encode_ack(self.role, ready, self.pub_counts, self.sub_counts)
        self._ack_pub.publish(self._ack_msg)

    def _ready_tick(self) -> None:
        if self.started:
            self._ready_timer.cancel()
            return
        if self.ready():
            self.ack(ready=True)
            return
        self._waited += 1
        if self._waited % int(READY_WARN_S / READY_PERIOD_S) == 0:
            waiting = self.unmatched() or ['/sim/ack: no driver subscribed']
            self.node.get_logger().warning('waiting for peers: ' + '; '.join(waiting))
