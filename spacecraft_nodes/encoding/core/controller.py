"""The encoded controller of one link: observer + PD on ``x_hat``, slave circuit, encoder.

Per link sample ``k`` (stamp ``t_k``) the controller needs two parts that reach it on different
topics in no guaranteed order: the measurement ``y_rx(t_k)`` and (with the circuits) the sync
scalar ``xi_rx(t_k)``.  :class:`EncodedController` pairs them by stamp; sample ``k`` is used once
both parts are in.  It then advances the observer and the slave over the periods since the last
used sample (held innovation over the first, zero innovation over any further, skipped ones) and
samples them, in the order of :mod:`.continuous_loop`:

``nu = y_rx - C x_hat``, ``r = ||nu||``, ``u = -K x_hat``; slave innovation latched;
``u_tx = (1 + eps xi_hat) u``.

A sample older than the last one used is ignored; an incomplete one is dropped once a later one
completes (at most :data:`MAX_PENDING` are kept).
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from spacecraft_nodes.encoding.core.chua import ChuaSlave
from spacecraft_nodes.encoding.core.continuous_loop import ObserverPD
from spacecraft_nodes.encoding.core.encoding import Encoder

__all__ = ['EncodedSample', 'EncodedController', 'MAX_PENDING']

MAX_PENDING = 1000


@dataclass(frozen=True)
class EncodedSample:
    """What the controller computed for one link sample."""

    t_ns: int
    u_tx: NDArray[np.float64]      # the command sent, N m
    residual: float                # ||y_rx - C x_hat||
    x_hat: NDArray[np.float64]     # observer state used (rad/s, rad)
    xi_hat: float | None           # the slave's xi_hat used by the encoder (None: no circuits)
    guard_active: bool             # the encoder clipped xi_hat for this sample


class EncodedController:
    """Stamp pairing and the per-sample update (module docstring).

    Parameters
    ----------
    observer : ObserverPD
    period_s : float
        Link period ``T``, s.
    slave, encoder : ChuaSlave and Encoder, or None
        The circuit side (both or neither).
    chua_substeps : int
        RK4 steps of the slave per link period.
    """

    def __init__(self, observer: ObserverPD, period_s: float, slave: ChuaSlave | None = None,
                 encoder: Encoder | None = None, chua_substeps: int = 4):
        self.observer = observer
        self.period_s = float(period_s)
        self.slave = slave
        self.encoder = encoder
        self.chua_substeps = int(chua_substeps)
        self._pending: OrderedDict[int, dict] = OrderedDict()
        self._k_last: int | None = None
        self.last_stamp_ns = -1

    @property
    def needs_sync(self) -> bool:
        return self.slave is not None

    def offer(self, t_ns: int, key: str, value) -> EncodedSample | None:
        """Add part ``key`` (``'y'`` or ``'xi'``) of sample ``t_ns``; the sample once complete."""
        if t_ns <= self.last_stamp_ns:
            return None
        entry = self._pending.setdefault(t_ns, {})
        entry[key] = value
        if 'y' in entry and ('xi' in entry or self.slave is None):
            while self._pending and next(iter(self._pending)) <= t_ns:
                self._pending.popitem(last=False)
            return self._sample(t_ns, entry['y'], entry.get('xi'))
        if len(self._pending) > MAX_PENDING:
            self._pending.popitem(last=False)
        return None

    def _sample(self, t_ns: int, y, xi_rx) -> EncodedSample:
        k = int(round(t_ns / (self.period_s * 1e9)))
        obs, slave = self.observer, self.slave
        if self._k_last is not None:
            for i in range(k - self._k_last):
                if i == 1:   # a skipped sample: propagate open-loop (zero innovations)
                    obs.nu = np.zeros_like(obs.nu)
                    if slave is not None:
                        slave.e_held = np.zeros_like(slave.e_held)
                obs.advance(0.0, self.period_s)
                if slave is not None:
                    slave.advance(0.0, self.period_s, self.chua_substeps)
        self._k_last = k
        self.last_stamp_ns = t_ns
        u, r = obs.sample(y)
        x_hat = np.array(obs.x_hat)
        if slave is None:
            return EncodedSample(t_ns, u, float(r), x_hat, None, False)
        xi_hat = slave.xi_hat.copy()
        slave.receive(xi_rx)
        u_tx = self.encoder.encode(t_ns / 1e9, u, xi_hat)
        return EncodedSample(t_ns, u_tx, float(r), x_hat, float(xi_hat),
                             bool(self.encoder.last_guard_active))
