"""The lockstep driver: publishes ``/clock`` one tick at a time and the scenario's events.

Tick ``k`` (``t_k = k * Ts``) goes like this:

1. the recorder is told the new time ``t_k`` (every message of the tick is logged at ``t_k``);
2. what is due at ``t_k`` — scheduled events, queued live commands, replayed messages
   (:mod:`~spacecraft_nodes.run.events`, :mod:`~spacecraft_nodes.run.replay`) — is published; the
   driver waits until the graph is quiescent, so every node holds them before the tick's samples;
3. ``/clock`` = ``t_k`` is published: the plant integrates to ``t_k`` and samples, the link and the
   controller react, the torque comes back;
4. when the graph is quiescent again (:class:`~spacecraft_nodes.run.barrier.Barrier`) and, with
   ``realtime`` pacing, the wall clock has reached the tick's time
   (:class:`~spacecraft_nodes.run.pacing.Pacer`), tick ``k + 1`` begins.

Framed link (``link.frame_samples`` ``F > 1``, :mod:`spacecraft_nodes.core.link`): one tick is one
frame.  Tick 0 is the sample at ``t = 0``; tick ``m >= 1`` carries the samples
``(m - 1) F + 1 ... m F`` and its ``/clock`` is the time of the last of them, ``t_mF``.  Events and
live commands are relayed at the first tick whose first sample is at or after their sample, with
that sample's index and time (the sample they act from).  ``ticks_done`` counts link samples.
A replay re-publishes each tick's recorded messages at that tick's time, where the recorder
logged them: a frame's samples arrive together, as they did in the recorded run.

Threads: the driver runs in its executor's thread and, in a multi-process graph, in the reader
thread of the node processes' ack channels, which applies their acks and starts the next tick
itself (:meth:`SimDriver.attach_ack_channels`).  Whatever changes the driver's state holds its
lock; the recorder guards its buffer and its writer with its own.
"""
from __future__ import annotations

import json
import threading
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import String

from spacecraft_nodes.errors import BagWriteError
from spacecraft_nodes.graph.ack_channel import Record
from spacecraft_nodes.graph.commands import KINDS, CommandError, parse_command
from spacecraft_nodes.graph.common import timer_callback
from spacecraft_nodes.graph.contract import load_contract
from spacecraft_nodes.graph.lockstep import LockstepIO
from spacecraft_nodes.graph.messages import clock_cdr, tick_time_ns
from spacecraft_nodes.run.barrier import Barrier
from spacecraft_nodes.run.events import command_message, schedule_events
from spacecraft_nodes.run.pacing import LATE_SLACK_S, Pacer

__all__ = ['SimDriver']

# at most one "fell behind" warning per this many wall seconds
_LATE_WARNING_PERIOD_S = 5.0


class SimDriver(Node):
    """Publishes the clock and events; advances when the graph's message counts balance.

    Parameters
    ----------
    scenario : spacecraft_nodes.scenario.Scenario
    recorder : spacecraft_nodes.run.recorder.Recorder or None
    realtime : float or None
        Pace simulation time at this multiple of wall time (1.0 = real time); None = as fast as
        the middleware allows.
    roles : the graph roles that run (default: every role of the contract)
    topics : the topics of this run (default: every contract topic)
    replay : spacecraft_nodes.run.replay.ReplaySource or None
        Recorded messages re-published tick by tick in place of the roles not running.
    """

    def __init__(self, scenario, recorder=None, realtime: float | None = None,
                 roles: list[str] | None = None, topics: list[str] | None = None, replay=None,
                 **node_kwargs):
        super().__init__('sim_driver', **node_kwargs)
        self.contract = load_contract()
        self.sample_time_s = scenario.sample_time_s
        self.frame_samples = int(scenario.link.frame_samples)
        self.n_ticks = scenario.n_frames   # lockstep ticks (one per frame; module docstring)
        self.recorder = recorder
        self.roles = roles or self.contract.graph_roles()
        topics = set(topics) if topics is not None else None  # None: every topic
        self.io = LockstepIO(self, 'sim_driver', acks=False)
        self.io.active_roles = set(self.roles) | {'sim_driver', 'recorder'}
        self.pub_clock = self.io.publisher('/clock')
        self.replay = replay
        self.replay_pubs = {t: self.io.publisher(t, as_replayer=True) for t in (replay.topics if replay else ())}
        # a publisher for each driver topic a running role subscribes to - or the recorder records
        # (a replay runs no controller/plant/network); commands are relayed only to running targets
        self.pubs = {t: self.io.publisher(t) for t in
                     ('/guidance/attitude_reference', '/plant/command', '/network/command')
                     if self._has_running_subscriber(t)
                     or (recorder is not None and (topics is None or t in topics))}
        self.barrier = Barrier(self.io.contract, self.roles, self.io,
                               recorder.io if recorder is not None else None, topics, set(self.replay_pubs),
                               getattr(recorder, 'by_call', ()))
        self.pacer = Pacer(self.sample_time_s * self.frame_samples, realtime)
        # scheduled events and live commands
        self.events = schedule_events(scenario)
        self._event_index = 0
        self._pending_commands: list = []  # validated live commands waiting for the next tick
        self.commands_accepted = 0
        self.commands_rejected = 0
        status = self.contract.topic('/sim/command_status')
        self.pub_status = self.create_publisher(String, status.ros_name, status.qos.profile())
        self.sub_command = self.create_subscription(String, self.contract.topic('/sim/command').ros_name, self._on_command,
                                                    self.contract.topic('/sim/command').qos.profile())
        # acks with their publisher's GID when the run admits only its own participants (the
        # EventsExecutor cannot call a callback with message info)
        self.sub_ack = self.create_subscription(String, self.contract.topic('/sim/ack').ros_name, self._on_ack if self.io.roster.enabled
                                                else (lambda msg: self._on_ack(msg, {})),
                                                self.contract.topic('/sim/ack').qos.profile())
        if recorder is not None:
            recorder.io.on_received = self.poll
        self.ack_channels = None   # AckChannels of the node processes (attach_ack_channels)
        self._channel_wake = None
        # held by whichever thread runs the driver: the executor's, or the channels' reader
        # (attach_ack_channels); re-entrant, as poll is re-entered from its own publications
        self._lock = threading.RLock()
        self._reader_failure: BaseException | None = None   # raised in the executor's thread
        self.tick = -1           # last tick whose /clock was published
        self._phase = 'idle'     # idle | events | clock | done
        self._polling = self._poll_again = False   # (poll: its loop)
        self.finished = False
        self.on_finished = None
        self.last_progress = time.monotonic()
        self._pace_timer = None
        self._held_by: list[str] = []
        self._last_late_warning = -float('inf')

    @property
    def realtime(self) -> float | None:
        return self.pacer.realtime

    def _has_running_subscriber(self, topic: str) -> bool:
        return any(r in self.roles for r in self.contract.topic(topic).subscribers)

    # -- live commands ------------------------------------------------------------------------
    def _status(self, payload: dict) -> None:
        self.pub_status.publish(String(data=json.dumps(payload, separators=(',', ':'))))

    def _on_command(self, msg: String) -> None:
        """Validate a live command on receipt; queue it for the next tick or reject it."""
        with self._lock:
            self._take_command(msg)

    def _take_command(self, msg: String) -> None:
        base = {}
        try:
            cmd, _spec = parse_command(msg.data)
            base = {'id': cmd.id, 'name': cmd.name, 'kind': cmd.kind, 'action': cmd.action}
            topic = f'/{KINDS[cmd.kind].target}/command'
            if topic not in self.pubs or not self._has_running_subscriber(topic):
                raise CommandError(f'target {KINDS[cmd.kind].target!r} is not running in this graph')
            if self._phase == 'done':
                raise CommandError('the run has ended')
        except CommandError as exc:
            self.commands_rejected += 1
            try:
                raw = json.loads(msg.data)
                if isinstance(raw, dict):
                    base = {k: str(raw.get(k))[:64] for k in ('id', 'name', 'kind', 'action') if k in raw}
            except (ValueError, RecursionError, TypeError):
                pass
            self._status({**base, 'status': 'rejected', 'reason': str(exc)})
            return
        self.commands_accepted += 1
        self._pending_commands.append((topic, cmd))
        sample = self.first_sample(max(self.tick + 1, 0))
        self._status({**base, 'status': 'accepted', 'tick': sample,
                      't_s': tick_time_ns(sample, self.sample_time_s) * 1e-9})

    # -- readiness and balance (the barrier) ----------------------------------------------------
    def _on_ack(self, msg: String, info: dict) -> None:
        """Take an ack; a malformed one, or one from a participant that has not proven the role
        it claims (:mod:`spacecraft_nodes.graph.trust`), is ignored with a log line."""
        with self._lock:
            error = self.barrier.on_ack(msg.data, lambda role: self.io.roster.admits({role}, info),
                                        self.ack_channels.roles if self.ack_channels is not None else ())
            if error:
                self.get_logger().error(error, throttle_duration_sec=2.0)
                return
            self.poll()

    def attach_ack_channels(self, channels, events_executor: bool = True) -> None:
        """Take the node processes' acks from ``channels``
        (:class:`~spacecraft_nodes.graph.ack_channel.AckChannels`) from now on; DDS acks claiming
        one of their roles are ignored.

        The channels' reader thread runs the driver itself (:meth:`_take_from_channels`): the
        tick's last ack starts the next tick in that thread, with no hand-over to the executor's
        (a wake passes two more threads: the EventsExecutor's timer thread, then its executor).
        It wakes this node's executor only for what that thread must act on (readiness, the
        run's end, a refused frame, a failure): by resetting a cancelled zero-period timer (the
        EventsExecutor has no guard conditions) or, for the other executors, by a guard
        condition."""
        self.ack_channels = channels
        if events_executor:
            timer = self.create_timer(0.0, timer_callback(self._hear_channels), autostart=False,
                                      clock=Clock(clock_type=ClockType.STEADY_TIME))
            self._channel_wake = timer
            channels.start(timer.reset, self._take_from_channels)
        else:
            guard = self.create_guard_condition(self._hear_channels)
            channels.start(guard.trigger, self._take_from_channels)

    def _take_from_channels(self, items, errors: list) -> bool:
        """In the channels' reader thread: apply a batch of acks and records in arrival order --
        each ack replaces its role's counts in the barrier, each record goes to the recorder's
        buffer, before the ack that counts it -- then advance if the graph is quiescent
        (:meth:`poll`), all under the driver's lock; answer whether the executor's thread must
        hear of it (:meth:`attach_ack_channels`).  An exception is raised there, not lost with
        this thread."""
        try:
            with self._lock:
                barrier, news = self.barrier, False
                for item in items:
                    if type(item) is not Record:
                        news = news or (item.ready and item.role not in barrier.ready_roles)
                        barrier.take(item)
                    elif self._recorded_from_channel(item):
                        self.recorder.take(item.topic, item.messages)
                    else:
                        errors.append(f'ignored a record from {item.role} on {item.topic}: the '
                                      'recorder does not take that topic from its channel')
                self.poll()
                return news or self._phase in ('idle', 'done')
        except BaseException as exc:   # (the thread would end with it, and the run stall)
            if self._reader_failure is None:
                self._reader_failure = exc
            self._phase = 'done'
            return True

    def _hear_channels(self) -> None:
        """On a wake of the channels' reader: raise its failure, log what it refused, and
        advance if the graph is quiescent."""
        if self._channel_wake is not None:
            self._channel_wake.cancel()   # before draining: a wake issued after it resets it again
        for error in self.ack_channels.drain():
            self.get_logger().error(error, throttle_duration_sec=2.0)
        failure, self._reader_failure = self._reader_failure, None
        if failure is not None:
            raise failure
        self.poll()

    def _recorded_from_channel(self, record) -> bool:
        return (self.recorder is not None and record.topic in self.recorder.by_call
                and record.topic in self.recorder.io.sub_counts
                and record.role in self.io.contract.topic(record.topic).publishers)

    def attach_local(self, io) -> None:
        """Take the acks of a node of this process (its ``LockstepIO``) by a call, and read its
        counts themselves (in-process graphs)."""
        self.barrier.share_counts(io.role, io.pub_counts, io.sub_counts)
        io.ack_sink = self.take_local_ack

    def take_local_ack(self, ack) -> None:
        """An ack handed over by a node of this process (``LockstepIO.ack_sink``, in-process graphs)."""
        if ack.role not in self.barrier.roles:
            self.get_logger().error(f'ignored local ack from a role not running: {ack.role!r}',
                                    throttle_duration_sec=2.0)
            return
        with self._lock:
            self.barrier.take(ack)
            self.poll()

    def graph_ready(self) -> bool:
        return self.barrier.ready()

    def not_ready(self) -> list[str]:
        return self.barrier.not_ready()

    def quiescent(self) -> bool:
        return self.barrier.quiescent()

    def imbalances(self) -> list[str]:
        return self.barrier.imbalances()

    # -- the tick -----------------------------------------------------------------------------
    def start(self) -> None:
        with self._lock:
            self.pacer.start()
            self._phase = 'clock'  # as if tick -1 had just been published
            if self.realtime is not None:
                self._pace_timer = self.create_timer(0.001, timer_callback(self.poll),
                                                     clock=Clock(clock_type=ClockType.STEADY_TIME))
            self.poll()

    def poll(self) -> None:
        """Advance if the graph is quiescent (called after every ack, and after the driver's own
        publications).

        What the driver publishes may leave the graph quiescent at once: no running node
        subscribes to it (a replay's ``/clock``), and the recorder takes it by a call, which
        acks nothing.  No ack would then ever come to test the barrier again, so the driver tests
        it itself after each phase's publications, in this loop rather than by recursion (a run
        of such ticks would otherwise nest one call per tick)."""
        with self._lock:
            if self._polling:          # called from within the loop (a publication): test again there
                self._poll_again = True
                return
            self._polling = True
            try:
                self._poll_again = True
                while self._poll_again:
                    self._poll_again = False
                    self._advance()
            finally:
                self._polling = False

    def _advance(self) -> None:
        """One step of :meth:`poll`: publish the next phase if the barrier holds nothing back."""
        if self._phase in ('idle', 'done'):
            return
        if not self.barrier.quiescent():
            self._note_who_holds_the_barrier()
            return
        self.last_progress = time.monotonic()
        if self._phase == 'events':
            self._publish_clock()
            return
        nxt = self.tick + 1
        if nxt >= self.n_ticks:
            self._finish()
            return
        if self.realtime is not None:
            self._keep_pace(nxt)
            if not self.pacer.may_start(nxt):
                return
        self._begin_tick(nxt)

    def _note_who_holds_the_barrier(self) -> None:
        if self.realtime is not None and not self._held_by and self.tick >= 0 \
                and time.monotonic() > self.pacer.due(self.tick + 1) + LATE_SLACK_S:
            self._held_by = self.barrier.lagging_roles()

    def _keep_pace(self, tick: int) -> None:
        """Pacing policy (see :mod:`~spacecraft_nodes.run.pacing`): no catching up after a delay."""
        late = self.pacer.catch_up(tick)
        if late and time.monotonic() - self._last_late_warning >= _LATE_WARNING_PERIOD_S:
            self._last_late_warning = time.monotonic()
            who = ', '.join(self._held_by) or 'the graph'
            self.get_logger().warning(
                f'tick {tick}: {who} fell {late:.2f} s behind real time x{self.realtime:g}; '
                f'pacing resumes from here (lost time is not made up)')
        if late:
            self._held_by = []

    def first_sample(self, tick: int) -> int:
        """Index of the first link sample of tick ``tick`` (module docstring, framed link)."""
        return tick if self.frame_samples == 1 or tick == 0 else (tick - 1) * self.frame_samples + 1

    def _begin_tick(self, tick: int) -> None:
        self.tick = tick
        t_ns = tick_time_ns(tick * self.frame_samples, self.sample_time_s)
        # the previous tick's messages go to the bag after this tick's first publications
        ended = self.recorder.start_tick(t_ns) if self.recorder is not None else None
        published = False
        first = self.first_sample(tick)
        for topic, msg, label in self._due_messages(first, tick_time_ns(first, self.sample_time_s)):
            self.pubs[topic].publish(msg)
            self.get_logger().info(f't={t_ns * 1e-9:.3f} s: {label}')
            published = True
        if self.replay is not None:
            for topic, data in self.replay.messages_at(t_ns):
                self.replay_pubs[topic].publish(data)
                published = True
        if published:
            self._phase = 'events'
            self._poll_again = True   # (poll's loop tests the barrier after these publications)
        else:
            self._publish_clock()
        if ended is not None:
            try:
                self.recorder.write_tick(ended)
            except BagWriteError:   # no more ticks: the orchestrator ends the run with it
                self.stop()

    def _due_messages(self, tick: int, t_ns: int):
        """(topic, message, log label) of the scheduled events and live commands due at ``tick``."""
        while self._event_index < len(self.events) and self.events[self._event_index].tick <= tick:
            ev = self.events[self._event_index]
            self._event_index += 1
            if ev.topic in self.pubs and (ev.topic == '/guidance/attitude_reference'
                                          or self._has_running_subscriber(ev.topic)):
                yield ev.topic, ev.message(tick, t_ns), ev.label
        commands, self._pending_commands = self._pending_commands, []
        for topic, cmd in commands:
            yield topic, command_message(cmd, tick, t_ns), f'live command {cmd.kind} {cmd.action} {cmd.name}'

    def _publish_clock(self) -> None:
        self._phase = 'clock'
        self.pub_clock.publish(clock_cdr(tick_time_ns(self.tick * self.frame_samples, self.sample_time_s)))
        self._poll_again = True

    def _finish(self) -> None:
        self.stop()
        self.finished = True
        if self.on_finished is not None:
            self.on_finished()

    def stop(self) -> None:
        """Stop advancing (end, failure or interruption); the recorder keeps what it has."""
        with self._lock:
            self._phase = 'done'
            if self._pace_timer is not None:
                self._pace_timer.cancel()

    @property
    def ticks_done(self) -> int:
        """Link samples whose tick's /clock was published and (if finished) fully processed."""
        return 0 if self.tick < 0 else self.tick * self.frame_samples + 1
