"""Alarm events of a live run: the moments a detector raises a flag, in words.

The detectors publish their verdicts as 0/1 vectors (``/detector/alarm``,
``/encoding_detector/alarm``, ``/secure_estimator/suspected_sensors``: one entry per channel); an
operator watching live wants the *edges*: "encoding_detector: alarm on residual at 5.001 s".
:class:`AlarmEdges` turns the stream of vectors of one topic into those events (a flag that goes
from 0 to 1 raises, from 1 to 0 clears).  The command answers on ``/sim/command_status`` are
events too (:func:`command_event`).  No rclpy here.
"""
from __future__ import annotations

import json
from dataclasses import dataclass

__all__ = ['ALARM_TOPICS', 'AlarmEvent', 'AlarmEdges', 'command_event']

#: Topics whose JointState ``position`` holds one 0/1 flag per ``name`` entry.
ALARM_TOPICS = ('/detector/alarm', '/encoding_detector/alarm', '/secure_estimator/suspected_sensors')


@dataclass(frozen=True)
class AlarmEvent:
    """One event: ``t_s`` simulation time, ``level`` 'warning' (raised) or 'info', ``source`` the
    topic or role, ``text`` one line for the operator."""

    t_s: float
    level: str
    source: str
    text: str


class AlarmEdges:
    """Edges of the 0/1 flags on one alarm topic."""

    def __init__(self, topic: str):
        self.topic = topic
        self._raised: set[str] = set()

    def update(self, t_s: float, names, flags) -> list[AlarmEvent]:
        """Events for the flags that changed since the previous vector (``flags`` > 0.5 = raised)."""
        now = {str(n) for n, f in zip(names, flags) if f > 0.5}
        source = self.topic.strip('/').split('/')[0]
        out = [AlarmEvent(t_s, 'warning', source, f'{source}: alarm raised on {n} at {t_s:.3f} s')
               for n in sorted(now - self._raised)]
        out += [AlarmEvent(t_s, 'info', source, f'{source}: alarm cleared on {n} at {t_s:.3f} s')
                for n in sorted(self._raised - now)]
        self._raised = now
        return out


def command_event(t_s: float, status_json: str) -> AlarmEvent | None:
    """The event for one answer on ``/sim/command_status`` (None if it is not a JSON object)."""
    try:
        status = json.loads(status_json)
    except ValueError:
        return None
    if not isinstance(status, dict):
        return None
    state = str(status.get('status', '?'))
    who = status.get('role') or 'sim_driver'
    text = (f'command {status.get("kind")} {status.get("action")} {status.get("name")!s}: {state}'
            + (f' ({status["reason"]})' if status.get('reason') else '')
            + (f' at tick {status["tick"]}' if status.get('tick') is not None else ''))
    return AlarmEvent(t_s, 'warning' if state in ('rejected', 'failed') else 'info', str(who), text)
