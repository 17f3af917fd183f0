"""Recorder: writes the recorded topics of the contract and ``/rosout`` to a rosbag2 directory (MCAP).

What is written is a :class:`TopicSelection` (``spacecraft run --topics ... --exclude REGEX``,
like ``ros2 bag record``): by default every recorded contract topic, ``/rosout`` included.  The
recorder still subscribes to every recorded contract topic of the run, whatever is written,
because it is one of the lockstep barrier's subscribers (the contract adds it to every recorded
topic); an unselected topic's messages are dropped on arrival.  ``/rosout``
(``rcl_interfaces/msg/Log``, the nodes' log lines) is not a lockstep topic: a line is logged at the
simulation time of the tick in progress when it arrives; its stamps are wall-clock, so it is the
only topic that differs between two runs of the same scenario and seed, and
:func:`~spacecraft_nodes.bag.read_bag` keeps it apart from the data (``RunData.logs``).

Messages arrive serialised (``raw=True`` subscriptions) and go to the bag without being
deserialised.  The publishers of the recorder's own process (the driver's; in an in-process graph
every node's) hand their messages over by a call instead (:meth:`Recorder.take`, ``local_roles``),
and the node processes the orchestrator started send theirs with their acks, on their ack
channels (:mod:`spacecraft_nodes.graph.ack_channel`): the same bytes, counted as received in the
same way, without a DDS delivery and a callback each (:func:`recorded_by_call` says which topics).  A topic is written under its name in the recorder's namespace (``/sc1/plant/measurement``
for ``--namespace sc1``, :func:`~spacecraft_nodes.graph.contract.resolve_name`).  Each is logged at the simulation time of the tick it belongs to (the driver calls
:meth:`Recorder.start_tick` when it starts a tick), and the messages of one tick are written in a
fixed order (contract topic order, then arrival order on the topic, which is publish order; on a
topic with several publishers, such as ``/diagnostics``, whose messages of one tick may arrive in
either order, the order of their bytes), so the same scenario and seed give the same bag, message
for message.

Durability: the bag is closed (summary and ``metadata.yaml`` written) by :meth:`close`, which the
orchestrator calls on normal end, failure, Ctrl-C, SIGTERM and SIGHUP.  If the process is killed
(SIGKILL, power cut) it never closes, so the recorder also ends the current MCAP chunk and hands
the file to the OS at least every :data:`SYNC_PERIOD_S` of wall time (with an ``fsync`` in a
background thread), and writes the bag's custom data (version, scenario) beside it at open
(:data:`PENDING_CUSTOM_DATA`): what reached the disk is rebuilt into a valid bag by
:func:`spacecraft_nodes.bag.recover_bag`.
"""
from __future__ import annotations

import contextlib
import fcntl
import os
import re
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import yaml
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from spacecraft_nodes.errors import BagError, BagWriteError
from spacecraft_nodes.graph.contract import load_contract, resolve_name
from spacecraft_nodes.graph.lockstep import LockstepIO
from spacecraft_nodes.run import bag_writer

__all__ = ['Recorder', 'recorded_by_call', 'TopicSelection', 'TYPESTORE', 'ROS_DISTRO', 'ROSOUT', 'SYNC_PERIOD_S',
           'PENDING_CUSTOM_DATA', 'stamp_ros_distro']

TYPESTORE = Stores.ROS2_KILTED
#: the ROS distribution of the wheels (and of TYPESTORE), written to the bag's metadata
ROS_DISTRO = 'kilted'
#: the nodes' log topic (``rcl_interfaces/msg/Log``), recorded beside the data
ROSOUT = '/rosout'
# wall time between two chunk ends + fsync of an open bag: at most this much is lost to a SIGKILL
SYNC_PERIOD_S = 0.5
# the custom data of a bag that is still open (metadata.yaml holds it once the bag is closed)
PENDING_CUSTOM_DATA = 'custom_data.pending.yaml'


def stamp_ros_distro(bag_dir: str | Path) -> None:
    """Write :data:`ROS_DISTRO` into a closed bag's ``metadata.yaml`` (the ``rosbags`` writer puts
    its own name there); only that one line changes."""
    meta = Path(bag_dir) / 'metadata.yaml'
    text = meta.read_text()
    new = re.sub(r'^(\s*ros_distro:)\s*rosbags\s*$', rf'\g<1> {ROS_DISTRO}', text, count=1, flags=re.M)
    if new != text:
        meta.write_text(new)


@dataclass(frozen=True)
class TopicSelection:
    """Which topics a bag keeps, like ``ros2 bag record --topics T ... --exclude-regex REGEX``.

    ``topics`` (None: all) names the topics to keep; ``exclude`` is a regular expression
    (:func:`re.search`) whose matches are left out of them.  :meth:`check` refuses a selection
    that names a topic the run cannot record or that keeps nothing.
    """

    topics: tuple[str, ...] | None = None
    exclude: str | None = None

    def __post_init__(self):
        if self.exclude is not None:
            try:
                re.compile(self.exclude)
            except re.error as exc:
                raise BagError(f'--exclude {self.exclude!r}: not a regular expression ({exc})') from None

    def keeps(self, topic: str) -> bool:
        if self.topics is not None and topic not in self.topics:
            return False
        return self.exclude is None or re.search(self.exclude, topic) is None

    def check(self, recordable: list[str]) -> list[str]:
        """The recordable topics kept (``recordable``: the run's, ``/rosout`` included)."""
        unknown = [t for t in (self.topics or ()) if t not in recordable]
        if unknown:
            raise BagError(f'--topics: {", ".join(unknown)} not recorded in this run; recordable: '
                           + ' '.join(recordable))
        kept = [t for t in recordable if self.keeps(t)]
        if not kept:
            raise BagError('--topics/--exclude keep no topic: the bag would be empty')
        return kept


class _Fsyncer:
    """``fsync`` of the bag file in a thread of its own, so a slow disk never holds up a tick.

    It works on a duplicate of the file's descriptor, which stays valid after the writer closed
    the file (fsync of either descriptor pushes the same file to the disk).
    """

    def __init__(self, fileobj):
        self._fd = os.dup(fileobj.fileno())
        self._wake = threading.Event()
        self._stopping = False
        self._thread = threading.Thread(target=self._loop, name='bag-fsync', daemon=True)
        self._thread.start()

    def request(self) -> None:
        self._wake.set()

    def _loop(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            if self._stopping:
                return
            try:
                os.fsync(self._fd)
            except OSError:
                pass

    def close(self) -> None:
        """Stop the thread, then one last fsync of everything written."""
        self._stopping = True
        self._wake.set()
        self._thread.join()
        try:
            os.fsync(self._fd)
        except OSError:
            pass
        os.close(self._fd)


def recorded_by_call(contract, active_roles, local_roles) -> frozenset[str]:
    """The recorded lockstep topics whose running publishers (of ``active_roles``) are all of
    ``local_roles``, the roles that hand what they publish to :meth:`Recorder.take`."""
    active, local = set(active_roles), set(local_roles)
    return frozenset(t.name for t in contract.recorded()
                     if t.lockstep and set(t.publishers) & active <= local)


class Recorder(Node):
    """The bag writer of a run (module docstring).

    Parameters
    ----------
    bag_dir : the rosbag2 directory to create
    custom_data : the bag's custom data (version, scenario)
    topics : the contract topics of this run (None: every contract topic)
    roles : the roles running in this graph
    selection : what is written (None: every recorded topic and ``/rosout``)
    local_roles : the roles whose publishers hand their messages to :meth:`take` (the driver's,
        in an in-process graph every role, and the node processes with an ack channel): the
        lockstep topics only they publish (:func:`recorded_by_call`) are not subscribed to;
        None: every topic is subscribed to
    """

    def __init__(self, bag_dir: str | Path, custom_data: dict[str, str] | None = None,
                 topics: list[str] | None = None, roles: list[str] | None = None,
                 selection: TopicSelection | None = None, local_roles=None, **node_kwargs):
        super().__init__('recorder', **node_kwargs)
        self.selection = selection or TopicSelection()
        self.contract = load_contract()
        self.bag_dir = Path(bag_dir)
        typestore = get_typestore(TYPESTORE)
        self.writer = Writer(self.bag_dir, version=9, storage_plugin=StoragePlugin.MCAP)
        for key, value in (custom_data or {}).items():
            self.writer.set_custom_data(key, value)
        self.writer.open()
        self._write_batch = bag_writer.supports(self.writer)
        self._write_failure: BagWriteError | None = None   # the bag could not be written (_writing)
        self._closed = False
        # the buffer and the writer are used by the executor's thread and by the driver's, which
        # can be the ack channels' reader (sim_driver module docstring)
        self._lock = threading.RLock()
        (self.bag_dir / PENDING_CUSTOM_DATA).write_text(yaml.safe_dump(dict(custom_data or {})))
        # held while the bag is open (released by the OS if the process dies): a bag being recorded
        # is never "recovered" under the recorder (spacecraft_nodes.bag.being_recorded)
        self._recording_lock = open(self.bag_dir / PENDING_CUSTOM_DATA, 'rb')
        fcntl.flock(self._recording_lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        self.io = LockstepIO(self, 'recorder', acks=False)
        if roles is not None:
            self.io.active_roles = set(roles) | {'sim_driver', 'recorder'}
        # each written topic's (topic order, by content?, bag connection), with which its messages
        # are buffered.  By content: a topic with several publishers, whose messages of one tick
        # may arrive in either order, is written in the order of their bytes
        self._slots: dict[str, tuple[int, bool, object]] = {}
        recorded = [t for t in self.contract.recorded() if topics is None or t.name in topics]
        #: the topics of this run handed over by a call (:meth:`take`), not subscribed to
        names = {t.name for t in recorded}
        self.by_call = frozenset() if local_roles is None else recorded_by_call(
            self.io.contract, self.io.active_roles, local_roles) & names
        for i, topic in enumerate(recorded):
            if self.selection.keeps(topic.name):
                connection = self.writer.add_connection(  # the name in this namespace
                    resolve_name(topic.name, self.get_namespace(), self.contract), topic.type, typestore=typestore,
                    offered_qos_profiles=[topic.qos.rosbags_qos()])
                self._slots[topic.name] = (i, len(topic.publishers) > 1, connection)
            if topic.name == ROSOUT:
                self._subscribe_rosout(topic)
                continue
            if topic.name in self.by_call:
                self.io.sub_counts[topic.name] = 0
                continue
            self.io.subscription(topic.name, lambda data, _t=topic.name: self._on_message(_t, data),
                                 raw=True)
        self.t_ns = 0
        # the tick's messages: (topic order, rank, bytes, connection), sorted at write (_write)
        self._buffer: list[tuple[int, int, bytes, object]] = []
        self.counts = {t: 0 for t in self._slots}
        self._written_since_sync = False
        self._last_sync = time.monotonic()
        self._fsyncer = _Fsyncer(self.writer.storage.bio)
        self._sync_timer = self.create_timer(max(SYNC_PERIOD_S / 2, 0.01), self._sync_on_timer,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _subscribe_rosout(self, topic) -> None:
        """``/rosout`` outside the lockstep plumbing, so that readiness never waits for the log
        publishers; when the run admits only its own participants, a line from anyone else is
        dropped, as on every recorded topic (:mod:`spacecraft_nodes.graph.trust`)."""
        roles = frozenset(topic.publishers)
        if self.io.roster.enabled:
            def take(data, info):
                if self.io.roster.admits(roles, info):
                    self._on_message(ROSOUT, data)
        else:
            def take(data):
                self._on_message(ROSOUT, data)
        self.create_subscription(topic.msg_class(), ROSOUT, take, topic.qos.profile(), raw=True)

    def _on_message(self, topic: str, data: bytes) -> None:
        with self._lock:
            self._buffer_messages(topic, (data,))

    def _buffer_messages(self, topic: str, messages) -> None:
        slot = self._slots.get(topic)
        if slot is None or self._closed:
            return
        # sorted at write by (topic order, arrival or, for several publishers, content)
        order, by_content, connection = slot
        buffer = self._buffer
        for data in messages:
            buffer.append((order, 0 if by_content else len(buffer), bytes(data), connection))
        self.counts[topic] += len(messages)

    def take(self, topic: str, messages) -> None:
        """One publication of a publisher of this process (``local_roles``): its serialised
        messages (a sequence), received as one message of the topic (several for a framed run's
        frames message).  The driver is not polled here: the publisher's own ack, or the driver
        itself, follows."""
        with self._lock:
            self.io.sub_counts[topic] += 1
            self._buffer_messages(topic, messages)

    def start_tick(self, t_ns: int) -> tuple:
        """Start a new tick at ``t_ns`` and return the previous tick (its messages and time) for
        :meth:`write_tick`.  The driver writes it after publishing the new tick's first messages:
        the node processes then compute while this process writes the bag (on the critical path
        of every tick otherwise; the bag is the same)."""
        with self._lock:
            previous = (self._buffer, self.t_ns)
            self._buffer = []
            self.t_ns = int(t_ns)
            return previous

    def write_tick(self, tick: tuple) -> None:
        """Write the messages of a tick that :meth:`start_tick` ended."""
        self._write(*tick)
        self._sync_if_due()

    def flush(self) -> None:
        """Write the messages of the tick in progress (at :meth:`close`)."""
        self._write(*self.start_tick(self.t_ns))

    def _write(self, buffer: list, t_ns: int) -> None:
        """Write one tick's messages at ``t_ns``, in fixed order (module docstring)."""
        with self._lock:
            if not self._closed and self._write_failure is None and buffer:
                messages = [(connection, data) for _, _, data, connection in sorted(buffer)]
                with self._writing(t_ns):
                    if self._write_batch:   # the same bytes as Writer.write, one call (bag_writer.py)
                        bag_writer.write_messages(self.writer, t_ns, messages)
                    else:
                        for connection, data in messages:
                            self.writer.write(connection, t_ns, data)
                self._written_since_sync = True

    @contextlib.contextmanager
    def _writing(self, t_ns: int):
        """A failure to write the bag (``OSError``: the disk is full, an I/O error) as one
        :class:`BagWriteError`; nothing more is written after it (the run ends, :meth:`close`
        keeps what reached the disk)."""
        try:
            yield
        except OSError as exc:
            self._write_failure = BagWriteError(
                f'bag {self.bag_dir}: cannot write it at t = {t_ns * 1e-9:.3f} s ({exc.strerror or exc})')
            raise self._write_failure from None

    @property
    def write_failure(self) -> BagWriteError | None:
        """Why the bag could not be written, once it could not (nothing is written after)."""
        return self._write_failure

    def _sync_if_due(self) -> None:
        if time.monotonic() - self._last_sync >= SYNC_PERIOD_S:
            self.sync()

    def _sync_on_timer(self) -> None:
        with contextlib.suppress(BagWriteError):   # (kept in write_failure, for the orchestrator)
            self._sync_if_due()

    def sync(self) -> None:
        """End the MCAP chunk being built, hand the file to the OS and ask for an ``fsync``.

        The rosbags MCAP writer keeps a chunk in memory until it holds 1 MiB; ending it here bounds
        what a killed process loses to :data:`SYNC_PERIOD_S` of wall time (the OS keeps what was
        written if only the process dies; the fsync covers a power cut).
        """
        with self._lock:
            self._last_sync = time.monotonic()
            if self._closed or self._write_failure is not None or not self._written_since_sync:
                return
            storage = self.writer.storage
            with self._writing(self.t_ns):
                if storage.chunk.bio.tell():
                    storage.close_chunk()
                storage.bio.flush()
            self._fsyncer.request()
            self._written_since_sync = False

    def close(self) -> None:
        """Write what is buffered and close the bag (idempotent).  When the bag cannot be
        written, the rest is released, what reached the disk stays for ``spacecraft bag
        recover``, and a :class:`BagWriteError` says so."""
        with self._lock:
            if self._closed:
                return
            with contextlib.suppress(BagWriteError):   # (kept in write_failure)
                self.flush()
            self._closed = True
        self._sync_timer.cancel()
        if self._write_failure is None:
            with contextlib.suppress(BagWriteError):
                with self._writing(self.t_ns):
                    self.writer.close()
                    stamp_ros_distro(self.bag_dir)
        if self._write_failure is not None:
            self._end_unclosed()
        self._fsyncer.close()
        if self._write_failure is None:
            (self.bag_dir / PENDING_CUSTOM_DATA).unlink(missing_ok=True)
        self._recording_lock.close()
        if self._write_failure is not None:
            raise BagWriteError(f'{self._write_failure}; what reached the disk is kept: '
                                f'spacecraft bag recover {self.bag_dir}')

    def _end_unclosed(self) -> None:
        """The MCAP file of a bag that could not be written, as far as the disk takes it: the
        chunk still in memory, if it can be written now (a retried record after part of one is
        ignored by a recovery, which keeps what comes before), and no summary."""
        storage = self.writer.storage
        with contextlib.suppress(OSError):
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()
        with contextlib.suppress(OSError):
            storage.bio.close()

    @property
    def total_messages(self) -> int:
        """Data messages written (the log lines on ``/rosout`` not counted)."""
        return sum(n for t, n in self.counts.items() if t != ROSOUT)
