"""Feeding the UIO from two message streams: pairing by stamp and the missing-sample policy.

The UIO node (:mod:`spacecraft_nodes.fault_diagnosis.uio_node`) hears the measurement ``y(k)`` and the torque
``u(k)`` the plant held over ``[t_k, t_k+1)`` on two topics, each stamped ``t_k``.  Within a
lockstep tick, messages of different topics arrive in no guaranteed order (and ``u(k)`` is only
known once the plant has integrated over the interval, one tick after ``y(k)``), so
:class:`UIOStream` keys every input by its tick ``k = round(t_k / Ts)`` and runs
:meth:`~spacecraft_nodes.fault_diagnosis.core.uio.UnknownInputObserver.step` strictly in sample order, never in
arrival order:

* sample ``k`` is processed as soon as both ``y(k)`` and ``u(k)`` are in; its outputs are
  returned (stamped ``t_k``);
* a lost measurement (``y(k)`` never arrives, while a later sample's ``y`` already has): the
  observer predicts through sample ``k`` with ``u(k)`` and no correction (a NaN measurement:
  the detector's counters stay as they are); nothing is returned for ``k``.  Before the observer
  is initialised (no known initial state) such a sample is skipped;
* a lost torque (``u(k)`` never arrives, while a later ``u`` already has): ``u(k)`` is the last
  torque used (the plant's zero-order hold);
* an input for a sample already processed is stale and ignored; at most :data:`MAX_PENDING`
  incomplete samples are kept (the oldest is given up).

In this graph both inputs come from the plant (``/plant/measurement``, ``/plant/torque_applied``),
one of each per sample whatever the link does, so the two loss rules are a safety net (a replay
of a partial bag, a node restarted mid-run).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from spacecraft_nodes.fault_diagnosis.core.uio import UIOError, UIOStep, UnknownInputObserver

__all__ = ['MAX_PENDING', 'UIOOutput', 'UIOStream']

MAX_PENDING = 1000


class UIOOutput(NamedTuple):
    tick: int
    t_ns: int
    step: UIOStep


class UIOStream:
    """Stamp pairing in front of an :class:`UnknownInputObserver` (module docstring).

    Parameters
    ----------
    uio : UnknownInputObserver
    sample_time_s : float
    first_tick : int
        The first sample expected (0: the run's first sample, where a known initial state holds).
    """

    def __init__(self, uio: UnknownInputObserver, sample_time_s: float, first_tick: int = 0):
        self.uio = uio
        self.period_ns = int(round(float(sample_time_s) * 1e9))
        if self.period_ns <= 0:
            raise UIOError(f'sample_time_s must be > 0, got {sample_time_s}')
        self.next_tick = int(first_tick)
        self.pending: dict[int, dict] = {}
        self.u_last = np.zeros(uio.model.B_d.shape[1])
        self.stale = 0
        self.lost_measurements = 0
        self.lost_torques = 0
        self.errors: list[str] = []   # samples the observer refused (the node logs and clears them)

    def tick_of(self, t_ns: int) -> int:
        return int(round(int(t_ns) / self.period_ns))

    # -- inputs -------------------------------------------------------------------------------
    def measurement(self, t_ns: int, y) -> list[UIOOutput]:
        """Offer ``y(k)`` (SI, one value per channel; NaN = channel missing)."""
        y = np.asarray(y, dtype=float)
        if y.shape != (self.uio.suite.size,) or np.any(np.isinf(y)):
            raise UIOError(f'expected {self.uio.suite.size} values without Inf, got {y.tolist()}')
        return self._offer(t_ns, 'y', y)

    def torque(self, t_ns: int, u) -> list[UIOOutput]:
        """Offer the torque held over ``[t_k, t_k+1)`` (N m)."""
        u = np.asarray(u, dtype=float)
        if u.shape != self.u_last.shape or not np.all(np.isfinite(u)):
            raise UIOError(f'expected {self.u_last.size} finite torques, got {u.tolist()}')
        return self._offer(t_ns, 'u', u)

    def _offer(self, t_ns: int, key: str, value) -> list[UIOOutput]:
        k = self.tick_of(t_ns)
        if k < self.next_tick:
            self.stale += 1
            return []
        entry = self.pending.setdefault(k, {'t_ns': int(t_ns)})
        entry[key] = value
        out = self._drain()
        while len(self.pending) > MAX_PENDING:   # give up the oldest incomplete sample
            oldest = min(self.pending)
            self.pending.pop(oldest)
            self.next_tick = max(self.next_tick, oldest + 1)
        return out

    # -- processing in sample order -------------------------------------------------------------
    def _later(self, k: int, key: str) -> bool:
        return any(j > k and key in e for j, e in self.pending.items())

    def _drain(self) -> list[UIOOutput]:
        out = []
        while self.pending:
            k = self.next_tick
            entry = self.pending.get(k)
            if entry is None:
                if min(self.pending) > k and self._later(k, 'y') and self._later(k, 'u'):
                    entry = {'t_ns': k * self.period_ns}   # both inputs of sample k lost
                else:
                    break
            has_y, has_u = 'y' in entry, 'u' in entry
            if not has_u and not self._later(k, 'u'):
                break                                       # u(k) may still come
            if not has_y and not self._later(k, 'y'):
                break                                       # y(k) may still come
            u = entry['u'] if has_u else self.u_last
            self.lost_torques += not has_u
            self.pending.pop(k, None)
            self.next_tick = k + 1
            self.u_last = u
            t_s = entry['t_ns'] * 1e-9
            try:
                if has_y:
                    out.append(UIOOutput(k, entry['t_ns'], self.uio.step(entry['y'], u, t_s)))
                else:
                    self.lost_measurements += 1
                    if self.uio.robust.initialised:
                        self.uio.step(np.full(self.uio.suite.size, np.nan), u, t_s)
            except UIOError as exc:     # e.g. a first sample that does not fix the state: skip it
                self.errors.append(f'sample at t={t_s:.3f} s skipped: {exc}')
        return out
