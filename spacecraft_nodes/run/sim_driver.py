"""The lockstep driver: publishes ``/clock`` one tick at a time and the scenario's events.

Tick ``k`` (``t_k = k * Ts``) goes like this:

1. the recorder is told the new time ``t_k`` (every message of the tick is logged at ``t_k``);
2. events due at ``t_k`` (reference changes, ...) are published; the driver waits until the graph
   is quiescent, so every node holds them before the tick's samples exist;
3. ``/clock`` = ``t_k`` is published: the plant integrates to ``t_k`` and samples, the link and the
   controller react, the torque comes back;
4. when the graph is quiescent again (every message published on a lockstep topic has been
   received by every subscriber, see :mod:`spacecraft_nodes.graph.lockstep`) and, with
   ``realtime`` pacing, the wall clock has reached ``t_k / realtime``, tick ``k + 1`` begins.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import String

from spacecraft_nodes.graph.ack import AckError, parse_ack
from spacecraft_nodes.graph.commands import KINDS, Command, CommandError, parse_command
from spacecraft_nodes.graph.contract import load_contract
from spacecraft_nodes.graph.messages import tick_time_ns, to_time, vector3_stamped
from spacecraft_nodes.graph.lockstep import LockstepIO

__all__ = ['SimDriver', 'ScheduledEvent']

_DEG = math.pi / 180.0


@dataclass(frozen=True)
class ScheduledEvent:
    tick: int
    topic: str
    make: object  # callable(t_ns) -> message
    label: str


def schedule_events(scenario) -> list[ScheduledEvent]:
    """Map the scenario's events onto ticks (first tick at or after ``t_s``)."""
    out = []
    for ev in scenario.events:
        tick = int(math.ceil(ev.t_s / scenario.sample_time_s - 1e-9))
        if ev.type == 'reference':
            rad = [a * _DEG for a in ev.attitude_deg]
            out.append(ScheduledEvent(tick, '/guidance/attitude_reference',
                                      lambda t_ns, rad=rad: vector3_stamped(t_ns, rad),
                                      f'reference {list(ev.attitude_deg)} deg'))
        elif ev.type == 'command':
            cmd, _ = parse_command(json.dumps(ev.command))
            out.append(ScheduledEvent(tick, f'/{KINDS[cmd.kind].target}/command', cmd,
                                      f'command {cmd.kind} {cmd.action} {cmd.name}'))
    return sorted(out, key=lambda e: e.tick)


class SimDriver(Node):
    """Publishes the clock and events; advances when the graph's message counts balance.

    Parameters
    ----------
    scenario : spacecraft_nodes.scenario.Scenario
    recorder : spacecraft_nodes.run.recorder.Recorder or None
    realtime : float or None
        Pace simulation time at this multiple of wall time (1.0 = real time); None = as fast as
        the middleware allows.
    """

    def __init__(self, scenario, recorder=None, realtime: float | None = None,
                 roles: list[str] | None = None, topics: list[str] | None = None, replay=None,
                 **node_kwargs):
        super().__init__('sim_driver', **node_kwargs)
        self.contract = load_contract()
        self.scenario = scenario
        self.sample_time_s = scenario.sample_time_s
        self.n_ticks = scenario.n_ticks
        self.recorder = recorder
        if realtime is not None and not realtime > 0:
            raise ValueError(f'realtime factor must be > 0, got {realtime}')
        self.realtime = realtime
        self.roles = roles or self.contract.graph_roles()
        self.topics = set(topics) if topics is not None else None  # None: every topic
        self.io = LockstepIO(self, 'sim_driver', acks=False)
        self.io.active_roles = set(self.roles) | {'sim_driver', 'recorder'}
        self.pub_clock = self.io.publisher('/clock')
        # replay: recorded messages re-published tick by tick in place of the roles not running
        self.replay = replay
        self.replay_pubs = {t: self.io.publisher(t, as_replayer=True) for t in (replay.topics if replay else ())}
        # a publisher for each driver topic a running role subscribes to - or the recorder records:
        # it waits for one (a replay runs no controller/plant/network); commands and scheduled
        # command events are relayed only to running targets (_topic_has_running_subscriber)
        self.pubs = {t: self.io.publisher(t) for t in
                     ('/guidance/attitude_reference', '/plant/command', '/network/command')
                     if self._topic_has_running_subscriber(t)
                     or (recorder is not None and (self.topics is None or t in self.topics))}
        status = self.contract.topic('/sim/command_status')
        self.pub_status = self.create_publisher(String, status.name, status.qos.profile())
        self.sub_command = self.create_subscription(String, '/sim/command', self._on_command,
                                                    self.contract.topic('/sim/command').qos.profile())
        self._pending_commands: list = []  # validated live commands waiting for the next tick
        self.commands_accepted = 0
        self.commands_rejected = 0
        self.events = schedule_events(scenario)
        self._event_index = 0
        self.acks: dict[str, dict] = {}
        self.ready_roles: set[str] = set()
        self.sub_ack = self.create_subscription(String, '/sim/ack', self._on_ack if self.io.roster.enabled
                                                else (lambda msg: self._on_ack(msg, {})),
                                                self.contract.topic('/sim/ack').qos.profile())
        if recorder is not None:
            recorder.io.on_received = self.poll
        self.tick = -1           # last tick whose /clock was published
        self._phase = 'idle'     # idle | events | clock | done
        self.finished = False
        self.on_finished = None
        self.last_progress = time.monotonic()
        self._wall_start = None
        self._pace_timer = None
        self._clock_msg = ClockMsg()
        self._plan = None

    def _topic_has_running_subscriber(self, topic: str) -> bool:
        return any(r in self.roles for r in self.contract.topic(topic).subscribers)

    # -- live commands ------------------------------------------------------------------------
    def _status(self, payload: dict) -> None:
        self.pub_status.publish(String(data=json.dumps(payload, separators=(',', ':'))))

    def _on_command(self, msg: String) -> None:
        """Validate a live command on receipt; queue it for the next tick or reject it."""
        base = {}
        try:
            cmd, _spec = parse_command(msg.data)
            base = {'id': cmd.id, 'name': cmd.name, 'kind': cmd.kind, 'action': cmd.action}
            topic = f'/{KINDS[cmd.kind].target}/command'
            if topic not in self.pubs or not self._topic_has_running_subscriber(topic):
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
        tick = max(self.tick + 1, 0)
        self._status({**base, 'status': 'accepted', 'tick': tick,
                      't_s': tick_time_ns(tick, self.sample_time_s) * 1e-9})

    def _relay(self, topic: str, cmd, tick: int, t_ns: int) -> None:
        payload = {**cmd.model_dump(), 'tick': tick, 't_s': t_ns * 1e-9}
        self.pubs[topic].publish(String(data=json.dumps(payload, separators=(',', ':'))))

    # -- readiness --------------------------------------------------------------------------
    def graph_ready(self) -> bool:
        local_ok = self.io.ready() and (self.recorder is None or self.recorder.io.ready())
        return local_ok and all(r in self.ready_roles for r in self.roles)

    def not_ready(self) -> list[str]:
        out = [f'{r}: no readiness ack yet' for r in self.roles if r not in self.ready_roles]
        out += [f'sim_driver {u}' for u in self.io.unmatched()]
        if self.recorder is not None:
            out += [f'recorder {u}' for u in self.recorder.io.unmatched()]
        return out

    def _on_ack(self, msg: String, info: dict) -> None:
        """Take an ack from one of the run's own nodes: a stranger's, or one that claims a role
        its participant has not proven, or a malformed one is ignored with a log line."""
        try:
            ack = parse_ack(msg.data, self.roles)
        except AckError as exc:
            self.get_logger().error(f'ignored ack: {exc}', throttle_duration_sec=2.0)
            return
        if not self.io.roster.admits({ack.role}, info):
            self.get_logger().error(f'ignored ack for role {ack.role!r} from a participant that is '
                                    'not that role of this run', throttle_duration_sec=2.0)
            return
        self.acks[ack.role] = {'pub': ack.pub, 'sub': ack.sub}
        if ack.ready:
            self.ready_roles.add(ack.role)
        self.poll()

    # -- lockstep ---------------------------------------------------------------------------
    def _counts(self, role: str):
        if role == 'sim_driver':
            return self.io.pub_counts, self.io.sub_counts
        if role == 'recorder':
            return {}, (self.recorder.io.sub_counts if self.recorder else {})
        ack = self.acks.get(role)
        return (ack['pub'], ack['sub']) if ack else ({}, {})

    def _barrier_plan(self):
        """(topic, publisher roles, subscriber roles) of every lockstep topic in this graph."""
        if self._plan is None:
            active = set(self.roles) | {'sim_driver'} | ({'recorder'} if self.recorder else set())
            self._plan = []
            for t in self.io.contract.lockstep_topics():
                if self.topics is not None and t.name not in self.topics:
                    continue
                pubs = tuple(r for r in t.publishers if r in active)
                if t.name in self.replay_pubs:
                    pubs = ('sim_driver',)
                subs = tuple(r for r in t.barrier_subscribers if r in active)
                if pubs and subs:
                    self._plan.append((t.name, pubs, subs))
        return self._plan

    def _balance(self):
        """Yield (topic, subscriber, received, published) for every unbalanced pair."""
        counts = self._counts
        for name, pubs, subs in self._barrier_plan():
            published = 0
            for r in pubs:
                published += counts(r)[0].get(name, 0)
            for r in subs:
                got = counts(r)[1].get(name, 0)
                if got < published:  # '>' only if an outsider published on our topic: no stall
                    yield name, r, got, published

    def quiescent(self) -> bool:
        """Every message published on a lockstep topic has reached every subscriber."""
        return next(self._balance(), None) is None

    def imbalances(self) -> list[str]:
        """Lockstep topics whose published and received counts differ (for diagnostics)."""
        return [f'{name}: {r} received {got} of {pub}' for name, r, got, pub in self._balance()]

    def start(self) -> None:
        self._wall_start = time.monotonic()
        self._phase = 'clock'  # as if tick -1 had just been published
        if self.realtime is not None:
            self._pace_timer = self.create_timer(0.001, self.poll,
                                                 clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.poll()

    def poll(self) -> None:
        """Advance if the graph is quiescent (called after every ack and recorded message)."""
        if self._phase in ('idle', 'done') or not self.quiescent():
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
            due = self._wall_start + nxt * self.sample_time_s / self.realtime
            if time.monotonic() < due:
                return
        self.tick = nxt
        t_ns = tick_time_ns(nxt, self.sample_time_s)
        if self.recorder is not None:
            self.recorder.set_time(t_ns)
        published = False
        while self._event_index < len(self.events) and self.events[self._event_index].tick <= nxt:
            ev = self.events[self._event_index]
            if isinstance(ev.make, Command):
                if ev.topic in self.pubs and self._topic_has_running_subscriber(ev.topic):
                    self._relay(ev.topic, ev.make, nxt, t_ns)
            else:
                self.pubs[ev.topic].publish(ev.make(t_ns))
            self.get_logger().info(f't={t_ns * 1e-9:.3f} s: {ev.label}')
            self._event_index += 1
            published = True
        if self.replay is not None:
            for topic, data in self.replay.messages_at(t_ns):
                self.replay_pubs[topic].publish(data)
                published = True
        for topic, cmd in self._pending_commands:
            self._relay(topic, cmd, nxt, t_ns)
            self.get_logger().info(f't={t_ns * 1e-9:.3f} s: live command {cmd.kind} {cmd.action} {cmd.name}')
            published = True
        self._pending_commands.clear()
        if published:
            self._phase = 'events'
            self.poll()
        else:
            self._publish_clock()

    def _publish_clock(self) -> None:
        self._phase = 'clock'
        self._clock_msg.clock = to_time(tick_time_ns(self.tick, self.sample_time_s))
        self.pub_clock.publish(self._clock_msg)

    def _finish(self) -> None:
        self._phase = 'done'
        self.finished = True
        if self._pace_timer is not None:
            self._pace_timer.cancel()
        if self.on_finished is not None:
            self.on_finished()

    def stop(self) -> None:
        """Stop advancing (failure or Ctrl-C); the recorder keeps what it has."""
        self._phase = 'done'
        if self._pace_timer is not None:
            self._pace_timer.cancel()

    @property
    def ticks_done(self) -> int:
        """Ticks whose /clock was published and (if finished) fully processed."""
        return self.tick + 1
