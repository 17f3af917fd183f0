"""What the driver publishes at a tick besides ``/clock``: scheduled events and live commands.

Scenario events (reference changes, commands) are mapped onto ticks (the first tick at or after
``t_s``); live commands from ``spacecraft inject`` (``/sim/command``) are validated on receipt and
queued for the next tick.  Both end up as ``(topic, message)`` pairs published before the tick's
clock, so every node holds them before the tick's samples exist.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass

from std_msgs.msg import String

from spacecraft_nodes.graph.commands import KINDS, Command, parse_command
from spacecraft_nodes.graph.messages import vector3_stamped

__all__ = ['ScheduledReference', 'ScheduledCommand', 'schedule_events', 'command_message']

_DEG = math.pi / 180.0


@dataclass(frozen=True)
class ScheduledReference:
    """From ``tick`` on, the controller tracks ``attitude_rad`` (roll, pitch, yaw)."""

    tick: int
    attitude_rad: tuple[float, float, float]
    label: str
    topic: str = '/guidance/attitude_reference'

    def message(self, tick: int, t_ns: int):
        return vector3_stamped(t_ns, list(self.attitude_rad))


@dataclass(frozen=True)
class ScheduledCommand:
    """At ``tick`` the driver relays ``command`` to its target node's command topic."""

    tick: int
    command: Command
    label: str

    @property
    def topic(self) -> str:
        return f'/{KINDS[self.command.kind].target}/command'

    def message(self, tick: int, t_ns: int) -> String:
        return command_message(self.command, tick, t_ns)


def command_message(cmd: Command, tick: int, t_ns: int) -> String:
    """The relayed form of a command: the command plus the tick and time it takes effect."""
    payload = {**cmd.model_dump(), 'tick': tick, 't_s': t_ns * 1e-9}
    return String(data=json.dumps(payload, separators=(',', ':')))


def schedule_events(scenario) -> list[ScheduledReference | ScheduledCommand]:
    """The scenario's events on ticks (first tick at or after ``t_s``), in tick order.

    Of several references that fall on one tick only the last (in file order) is kept: it is the
    one the controller would track, and the reference topic is latched with depth 1, so a second
    message in one tick would replace the first before every subscriber had counted it.
    """
    out = []
    for ev in scenario.events:
        tick = int(math.ceil(ev.t_s / scenario.sample_time_s - 1e-9))
        if ev.type == 'reference':
            out.append(ScheduledReference(tick, tuple(a * _DEG for a in ev.attitude_deg),
                                          f'reference {list(ev.attitude_deg)} deg'))
        elif ev.type == 'command':
            cmd, _ = parse_command(json.dumps(ev.command))
            out.append(ScheduledCommand(tick, cmd, f'command {cmd.kind} {cmd.action} {cmd.name}'))
    out = sorted(out, key=lambda e: e.tick)  # stable: file order within a tick
    last_reference = {e.tick: i for i, e in enumerate(out) if isinstance(e, ScheduledReference)}
    return [e for i, e in enumerate(out) if not isinstance(e, ScheduledReference) or last_reference[e.tick] == i]
