"""The ack channel: a node process's lockstep acks to the driver over an inherited socket, not DDS.

In a multi-process run the orchestrator creates one ``AF_UNIX`` ``SOCK_SEQPACKET`` socket pair per
node process and hands one end to the child (inherited descriptor, named in the environment
variable :data:`ACK_FD_ENV` as ``role:fd``).  The node then sends its acks
(:mod:`spacecraft_nodes.graph.lockstep`: the same counts, at the same points) on that socket instead
of publishing ``/sim/ack``: a datagram write instead of a DDS publication, and an ack no other
participant of the ROS domain can forge, since the role is the socket's, not a claim in the message.
Nodes started without the descriptor (standalone, ``--hosts`` segments started elsewhere) keep
the DDS ack.

Wire format (one datagram per frame; :func:`decode` is strict like
:func:`~spacecraft_nodes.graph.ack.parse_ack` and raises only :class:`~spacecraft_nodes.graph.ack.AckError`):

* layout ``b'L' + JSON {"pub": [topic, ...], "sub": [topic, ...]}``: the order of the counts in the
  count frames that follow (sent before the first count frame and whenever the node's topics change);
* counts ``b'C' + ready (one octet, 0 or 1) + one little-endian uint64 per topic`` (pub then sub, in
  layout order), each below 2**53;
* records ``b'R' + more (one octet, 0 or 1) + a piece of a record payload``: what the node
  published on the topics the driver's recorder takes from this channel (environment variable
  :data:`RECORD_TOPICS_ENV`, set by the orchestrator) since its last ack, sent just before that
  ack.  A payload longer than :data:`RECORD_PIECE_OCTETS` goes in several frames, each but the
  last with ``more`` = 1; the whole payload is a sequence of groups ``uint16 topic index (in the
  pub layout) + uint32 n + n x (uint32 octets + the message's serialised bytes)``
  (little-endian), at most :data:`MAX_RECORD_OCTETS`;
* records and counts ``b'A' + ready + the counts + a whole record payload``: the two above in one
  datagram, which is how an ack goes whose records fit in :data:`RECORD_PIECE_OCTETS` with the
  counts (every ack of the shipped graphs): the driver's reader wakes once per ack, not twice
  (a wake of its thread and of the driver's executor costs more than the frame's bytes).

The recorder of the driver's process then needs no DDS subscription to those topics: the same
bytes as the node published, in publish order, handed over with the ack that counts them
(:class:`Record`; :meth:`spacecraft_nodes.run.recorder.Recorder.take`), so each of the node's
publications reaches one reader on DDS instead of two.

On the driver's side a reader thread (:class:`AckChannels`) waits on every node's socket and
decodes the frames.  The driver's reader hands each batch to the driver in that thread
(:meth:`~spacecraft_nodes.run.sim_driver.SimDriver.attach_ack_channels`): the acks update the
barrier's counts, the records go to the recorder's buffer, and the tick's last ack starts the
next tick there; ``wake()`` calls the driver's executor only for what its own thread must act on
(readiness, the run's end, a refused frame, a failure), not after each ack (each wake passes the
executor's threads).  A wake may be lost: rmw_fastrtps clears a guard condition's trigger after
reading it (``rmw_wait``: read, then ``set_trigger_value(false)``), so a trigger from this thread
between the two is gone, and with it the tick's end -- the graph would stall.  The reader
therefore wakes the driver again every :data:`REWAKE_S` until a drain has heard its last wake.
"""
from __future__ import annotations

import collections
import json
import os
import selectors
import socket
import struct
import threading

from spacecraft_nodes.graph.ack import MAX_ACK_OCTETS, MAX_COUNT, MAX_TOPICS, Ack, AckError, _is_topic

__all__ = ['ACK_FD_ENV', 'RECORD_TOPICS_ENV', 'REWAKE_S', 'RECORD_PIECE_OCTETS', 'MAX_RECORD_OCTETS',
           'Record', 'AckSender', 'AckDecoder', 'AckChannels', 'sender_from_environment',
           'record_topics_from_environment']

#: ``role:fd`` of the inherited ack socket of a node process.
ACK_FD_ENV = 'SPACECRAFT_ACK_FD'

#: Comma-separated topics whose publications a node sends on its ack channel, for the recorder.
RECORD_TOPICS_ENV = 'SPACECRAFT_RECORD_TOPICS'

#: Largest piece of a record payload in one frame (a datagram well inside the socket's buffer).
RECORD_PIECE_OCTETS = 65536

#: Largest record payload (all the pieces of one ack's records); a node never comes near it.
MAX_RECORD_OCTETS = 64 * 1024 * 1024

#: While queued frames wait undrained, the reader wakes the driver again this often (s).
REWAKE_S = 0.005

_LAYOUT, _COUNTS, _RECORDS, _RECORDS_AND_COUNTS = b'L'[0], b'C'[0], b'R'[0], b'A'[0]
_COUNT = struct.Struct('<Q')
_GROUP = struct.Struct('<HI')
_OCTETS = struct.Struct('<I')
_LARGEST_FRAME = max(MAX_ACK_OCTETS, 2 + RECORD_PIECE_OCTETS)


class Record(collections.namedtuple('Record', 'role topic messages')):
    """Messages a node process published on ``topic`` (serialised bytes, in publish order),
    received on its ack channel."""


class AckSender:
    """A node's end of its ack channel: :meth:`send` writes one ack (a layout frame first when the
    node's topics are new)."""

    def __init__(self, sock: socket.socket):
        self.sock = sock
        self._layout = None
        self._struct = None
        self._index: dict[str, int] = {}   # topic -> its place in the pub layout
        self._records: list = []           # (topic, [bytes]) since the last ack
        self.broken = False   # the driver's end is gone (run over): acks are dropped

    def record(self, topic: str, messages) -> None:
        """Keep one publication's serialised messages, sent with the next :meth:`send`."""
        self._records.append((topic, messages))

    def send(self, ready: bool, pub: dict, sub: dict) -> None:
        """One ack: the layout if it is new, the records kept since the last ack, the counts."""
        if self.broken:
            return
        layout = (tuple(pub), tuple(sub))
        try:
            if layout != self._layout:
                self.sock.send(b'L' + json.dumps({'pub': layout[0], 'sub': layout[1]},
                                                 separators=(',', ':')).encode())
                self._layout = layout
                self._struct = struct.Struct(f'<2c{len(pub) + len(sub)}Q')
                self._index = {t: i for i, t in enumerate(layout[0])}
            flag = b'\x01' if ready else b'\x00'
            if not self._records:
                self.sock.send(self._struct.pack(b'C', flag, *pub.values(), *sub.values()))
                return
            payload = self._record_payload()
            if self._struct.size + len(payload) <= 2 + RECORD_PIECE_OCTETS:   # one datagram
                self.sock.send(self._struct.pack(b'A', flag, *pub.values(), *sub.values()) + payload)
                return
            self._send_pieces(payload)
            self.sock.send(self._struct.pack(b'C', flag, *pub.values(), *sub.values()))
        except OSError:
            self.broken = True

    def _record_payload(self) -> bytes:
        records, self._records = self._records, []
        parts = []
        for topic, messages in records:
            parts.append(_GROUP.pack(self._index[topic], len(messages)))
            for m in messages:
                parts.append(_OCTETS.pack(len(m)))
                parts.append(m)
        return b''.join(parts)

    def _send_pieces(self, payload: bytes) -> None:
        view = memoryview(payload)
        for at in range(0, len(payload), RECORD_PIECE_OCTETS):
            more = b'\x01' if at + RECORD_PIECE_OCTETS < len(payload) else b'\x00'
            self.sock.send(b''.join((b'R', more, view[at:at + RECORD_PIECE_OCTETS])))

    def close(self) -> None:
        self.sock.close()


def sender_from_environment(role: str, environ=os.environ) -> AckSender | None:
    """The ack channel the orchestrator handed this process for ``role``, if any.  The variable is
    consumed (removed) by the role it names, so the descriptor is taken once per process; a
    malformed value, another role's or a descriptor that is not a datagram socket gives None
    (the node acks over DDS)."""
    value = environ.get(ACK_FD_ENV)
    if not value:
        return None
    owner, _, fd = value.rpartition(':')
    if owner != role:
        return None
    del environ[ACK_FD_ENV]
    if not fd.isdigit():
        return None
    try:
        sock = socket.socket(fileno=int(fd))
    except OSError:
        return None
    if sock.family != socket.AF_UNIX or sock.type != socket.SOCK_SEQPACKET:
        sock.detach()
        return None
    sock.setblocking(True)
    return AckSender(sock)


def record_topics_from_environment(environ=os.environ) -> frozenset[str]:
    """The topics this process sends on its ack channel for the recorder (:data:`RECORD_TOPICS_ENV`)."""
    return frozenset(t for t in environ.get(RECORD_TOPICS_ENV, '').split(',') if _is_topic(t))


class AckDecoder:
    """The driver's strict reader of one role's channel: :meth:`decode` turns a frame into an
    :class:`~spacecraft_nodes.graph.ack.Ack`, a list of :class:`Record` (a record frame that
    completes a payload; a records-and-counts frame: its records, then the Ack they precede), or
    None (a layout frame, a record piece), or raises AckError."""

    def __init__(self, role: str):
        self.role = role
        self._pub: tuple = ()
        self._sub: tuple = ()
        self._struct = None
        self._pieces: list[bytes] = []
        self._piece_octets = 0

    def _records(self, frame) -> list[Record] | None:
        if len(frame) < 2 or frame[1] not in (0, 1):
            raise AckError('record frame without its "more" octet (0 or 1)')
        self._piece_octets += len(frame) - 2
        if self._piece_octets > MAX_RECORD_OCTETS:
            self._pieces, self._piece_octets = [], 0
            raise AckError(f'record payload over {MAX_RECORD_OCTETS} octets')
        self._pieces.append(bytes(frame[2:]))
        if frame[1]:
            return None
        payload = b''.join(self._pieces)
        self._pieces, self._piece_octets = [], 0
        return self._payload_records(payload)

    def _payload_records(self, payload) -> list[Record]:
        out, at, n = [], 0, len(payload)
        while at < n:
            if at + _GROUP.size > n:
                raise AckError('record payload ends inside a group header')
            index, count = _GROUP.unpack_from(payload, at)
            at += _GROUP.size
            if index >= len(self._pub):
                raise AckError(f'record of topic index {index}, the layout has {len(self._pub)} topics')
            messages = []
            for _ in range(count):
                if at + _OCTETS.size > n:
                    raise AckError('record payload ends inside a message length')
                (size,) = _OCTETS.unpack_from(payload, at)
                at += _OCTETS.size
                if at + size > n:
                    raise AckError('record payload ends inside a message')
                messages.append(payload[at:at + size])
                at += size
            out.append(Record(self.role, self._pub[index], messages))
        return out

    def _names(self, doc, key) -> tuple:
        names = doc[key]
        if not isinstance(names, list):
            raise AckError(f'layout "{key}" must be a list of topics, got {type(names).__name__}')
        if len(names) > MAX_TOPICS:
            raise AckError(f'layout "{key}" lists {len(names)} topics (at most {MAX_TOPICS})')
        for n in names:
            if not isinstance(n, str) or not _is_topic(n):
                raise AckError(f'layout "{key}" has an entry that is not a topic name: {str(n)[:40]!r}')
        if len(set(names)) != len(names):
            raise AckError(f'layout "{key}" names a topic twice')
        return tuple(names)

    def decode(self, frame) -> Ack | list | None:
        if not isinstance(frame, (bytes, bytearray)) or not frame:
            raise AckError('empty ack frame')
        kind = frame[0]
        if kind == _RECORDS:
            if len(frame) > 2 + RECORD_PIECE_OCTETS:
                raise AckError(f'oversized record frame ({len(frame)} octets, at most {2 + RECORD_PIECE_OCTETS})')
            return self._records(frame)
        if kind == _RECORDS_AND_COUNTS:
            if len(frame) > 2 + RECORD_PIECE_OCTETS:
                raise AckError(f'oversized records-and-counts frame ({len(frame)} octets, '
                               f'at most {2 + RECORD_PIECE_OCTETS})')
            if self._pieces:
                self._pieces, self._piece_octets = [], 0
                raise AckError('records-and-counts frame while a record payload is incomplete')
            end = 2 + (self._struct.size if self._struct is not None else 0)   # (no layout: refused)
            ack = self._counts(frame[:end])
            return [*self._payload_records(bytes(frame[end:])), ack]
        if len(frame) > MAX_ACK_OCTETS:
            raise AckError(f'oversized ack frame ({len(frame)} octets, at most {MAX_ACK_OCTETS})')
        if kind == _LAYOUT:
            try:
                doc = json.loads(bytes(frame[1:]).decode('utf-8'))
            except (ValueError, RecursionError):
                raise AckError(f'ack layout is not JSON: {bytes(frame[:60])!r}') from None
            if not isinstance(doc, dict) or set(doc) != {'pub', 'sub'}:
                raise AckError('ack layout must be an object with exactly "pub" and "sub"')
            self._pub, self._sub = self._names(doc, 'pub'), self._names(doc, 'sub')
            self._struct = struct.Struct(f'<{len(self._pub) + len(self._sub)}Q')
            return None
        if kind != _COUNTS:
            raise AckError(f'unknown ack frame kind {bytes(frame[:1])!r}')
        return self._counts(frame)

    def _counts(self, frame) -> Ack:
        """The counts frame ``frame`` (of either kind: its kind octet is not read)."""
        if self._struct is None:
            raise AckError('ack counts before any layout')
        if len(frame) != 2 + self._struct.size:
            raise AckError(f'ack counts frame of {len(frame)} octets, the layout needs {2 + self._struct.size}')
        if frame[1] not in (0, 1):
            raise AckError(f'ack "ready" octet must be 0 or 1, got {frame[1]}')
        counts = self._struct.unpack_from(frame, 2)
        if any(c >= MAX_COUNT for c in counts):
            raise AckError('ack count out of range (at most 2**53)')
        n = len(self._pub)
        return Ack(self.role, bool(frame[1]), dict(zip(self._pub, counts[:n])),
                   dict(zip(self._sub, counts[n:])))


class AckChannels:
    """The driver's ends of the ack channels of a run's node processes.

    :meth:`create` makes a role's socket pair and returns the child's descriptor (for
    ``subprocess.Popen(pass_fds=...)``); :meth:`spawned` closes the child's end here once the child
    has it.  :meth:`start` runs the reader thread, which decodes the frames, hands them to
    ``take`` and calls ``wake()`` (thread-safe: wakes the driver's executor) when ``take`` asks or
    a frame was refused; :meth:`drain` (in the executor's thread) returns the refused frames'
    error lines.
    """

    def __init__(self):
        self._ends: dict[str, socket.socket] = {}
        self._child: dict[str, socket.socket] = {}
        self._decoders: dict[str, AckDecoder] = {}
        self.roles: set[str] = set()   # the roles given a channel (whose DDS acks are not theirs)
        self._errors: collections.deque = collections.deque()   # error lines of refused frames
        # wakes issued by the reader, and the count the driver's last drain had heard of
        self._woken = self._heard = 0
        self._take = None
        self._thread = None
        self._stop_r, self._stop_w = None, None
        self.wake = None

    def create(self, role: str) -> int:
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        self._ends[role], self._child[role] = ours, theirs
        self._decoders[role] = AckDecoder(role)
        self.roles.add(role)
        return theirs.fileno()

    def environment(self, role: str) -> dict:
        """The environment entry that names the child's descriptor for ``role``."""
        return {ACK_FD_ENV: f'{role}:{self._child[role].fileno()}'}

    def spawned(self, role: str) -> None:
        sock = self._child.pop(role, None)
        if sock is not None:
            sock.close()

    def start(self, wake, take) -> None:
        """Run the reader thread.  It hands each batch of decoded acks and records, in arrival
        order, to ``take(items, errors) -> bool`` in its own thread, which appends any error line
        to ``errors`` and answers whether the driver's executor must hear of the batch (the
        driver's answers yes only for what that thread acts on); ``wake()`` (thread-safe) then
        makes the executor call :meth:`drain`, as does a refused frame."""
        self.wake, self._take = wake, take
        self._stop_r, self._stop_w = os.pipe()
        self._thread = threading.Thread(target=self._read, name='ack-channels', daemon=True)
        self._thread.start()

    def _read(self) -> None:
        sel = selectors.DefaultSelector()
        sel.register(self._stop_r, selectors.EVENT_READ, None)
        for role, sock in self._ends.items():
            sel.register(sock, selectors.EVENT_READ, role)
        take, wake, errors = self._take, self.wake, self._errors
        decoders = self._decoders
        while True:
            ready = sel.select(REWAKE_S if self._heard != self._woken else None)
            if not ready:   # no drain since the last wake: it may have been lost (module docstring)
                if self._heard != self._woken:
                    wake()
                continue
            items, refused = [], len(errors)
            for key, _ in ready:
                role = key.data
                if role is None:
                    return
                try:
                    frame = key.fileobj.recv(_LARGEST_FRAME + 1)
                except OSError:
                    frame = b''
                if not frame:          # the child has gone: nothing more to read from it
                    sel.unregister(key.fileobj)
                    continue
                try:
                    got = decoders[role].decode(frame)
                except AckError as exc:
                    errors.append(f'ignored ack from {role} (its channel): {exc}')
                    continue
                if type(got) is list:
                    items += got
                elif got is not None:
                    items.append(got)
            if (items and take(items, errors)) or len(errors) > refused:
                self._woken += 1   # (after the batch's effects: a drain that sees it sees them)
                wake()

    def drain(self) -> list[str]:
        """The error lines of the frames refused (or of what ``take`` refused) since the last
        call.  Ends the reader's repeated wakes, for the wakes issued so far."""
        self._heard = self._woken
        errors = self._errors
        return [errors.popleft() for _ in range(len(errors))]

    def close(self) -> None:
        if self._thread is not None:
            os.write(self._stop_w, b'x')
            self._thread.join(timeout=2.0)
            self._thread = None
            os.close(self._stop_r)
            os.close(self._stop_w)
        for sock in (*self._ends.values(), *self._child.values()):
            sock.close()
        self._ends.clear()
        self._child.clear()
