"""Real-time pacing: when may tick ``k`` start, and what happens when the graph falls behind.

With a real-time factor ``X`` tick ``k`` starts no earlier than ``t_0 + k Ts / X`` of wall time.
Policy when a node falls behind (a slow or stopped node holds the lockstep barrier): the lost
wall time is *not* made up by running faster.  Once the graph is ready again after being late by
more than :data:`LATE_SLACK_S`, the wall-clock anchor ``t_0`` is moved so that simulated time
resumes at ``X`` times wall time from the current tick, and the driver logs one warning naming
the role(s) that held the barrier and how long.  A node that does not answer at all for the stall
timeout ends the run (the orchestrator reports it by name), with or without pacing.
"""
from __future__ import annotations

import time

__all__ = ['Pacer', 'LATE_SLACK_S', 'REALTIME_MIN', 'REALTIME_MAX', 'check_realtime']

# accepted real-time factors: slower than 1/1000 of real time waits minutes between ticks of a
# typical Ts, faster than 10^4 is no pacing at all (use no --realtime)
REALTIME_MIN = 1e-3
REALTIME_MAX = 1e4

# lateness (wall seconds behind schedule) tolerated before the anchor is moved and a warning logged
LATE_SLACK_S = 1.0


def check_realtime(realtime: float | None) -> None:
    """Raise ValueError (one line, with the bounds) unless ``realtime`` is None or in range."""
    if realtime is not None and not REALTIME_MIN <= realtime <= REALTIME_MAX:
        raise ValueError(f'--realtime must be between {REALTIME_MIN:g} and {REALTIME_MAX:g} '
                         f'(a multiple of real time), got {realtime!r}')


class Pacer:
    """Wall-clock schedule of the ticks for real-time factor ``realtime`` (None: no pacing)."""

    def __init__(self, sample_time_s: float, realtime: float | None):
        check_realtime(realtime)
        self.sample_time_s = sample_time_s
        self.realtime = realtime
        self.anchor = None
        self.behind_s = 0.0  # total wall time given up to late nodes

    def start(self) -> None:
        self.anchor = time.monotonic()

    def due(self, tick: int) -> float:
        return self.anchor + tick * self.sample_time_s / self.realtime

    def may_start(self, tick: int, now: float | None = None) -> bool:
        return self.realtime is None or (time.monotonic() if now is None else now) >= self.due(tick)

    def catch_up(self, tick: int, now: float | None = None) -> float:
        """If tick ``tick`` is late by more than LATE_SLACK_S, re-anchor; return the lateness."""
        if self.realtime is None:
            return 0.0
        now = time.monotonic() if now is None else now
        late = now - self.due(tick)
        if late <= LATE_SLACK_S:
            return 0.0
        self.anchor += late
        self.behind_s += late
        return late
