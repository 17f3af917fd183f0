"""Nonlinear encoding of the control channel (Joo, Qu and Namerikawa 2021; report, Task 4).

Encoder at the controller and decoder at the plant::

    u_tx = (1 + eps xi_hat) (-K x_hat)            (controller, slave copy xi_hat)
    u_rx = (u_tx + u_a) / (1 + eps xi)            (plant, master signal xi)

With ``xi_hat = xi`` and ``u_a = 0`` the factors cancel and the plant receives ``-K x_hat``
exactly (zero performance cost); an injected ``u_a`` arrives as ``u_a / (1 + eps xi)``, which the
attacker's model cannot reproduce, so the residual is driven by ``u_a eps xi / (1 + eps xi)``.

Guard.  ``eps |xi_hat| <= guard`` (0.5) at the encoder and ``eps |xi| <= guard`` at the decoder keep
both factors in ``[1 - guard, 1 + guard] = [0.5, 1.5]``.  It is enforced by clipping the chaotic
signal to ``|xi| <= guard / eps`` before it is used; every sample at which the clip is active is
reported (a boolean per call, counted by :class:`Encoder` / :class:`Decoder`).  Encoder and
decoder clip identically, so a synchronised pair still cancels exactly while the clip is active.

Admissible ``eps`` given the attractor bound ``|xi| <= xi_bound`` (2.3 for the double scroll):

* ``eps <= guard / xi_bound`` (0.217): the guard holds everywhere on the attractor and only clips
  off-attractor excursions (an unsynchronised slave, a tampered sync signal).  Larger values
  raise :class:`EncodingGuardError` unless ``allow_clipping_on_attractor=True``.
* ``eps < 1 / xi_bound`` (0.435) always: beyond it the raw divisor ``1 + eps xi`` reaches zero
  on the attractor and the clipped factor saturates over a large part of the orbit, so the guard
  would be carrying the decoder rather than guarding it; such ``eps`` raise even when clipping
  on the attractor is allowed.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from spacecraft_nodes.errors import EncodingError, EncodingGuardError

__all__ = [
    'EncodingError', 'EncodingGuardError', 'EncodingParameters', 'DEFAULT_EPS', 'GUARD',
    'XI_BOUND', 'TIME_TOLERANCE_S', 'guard_xi', 'encode', 'decode', 'Encoder', 'Decoder',
]

DEFAULT_EPS = 0.15
GUARD = 0.5
XI_BOUND = 2.3
TIME_TOLERANCE_S = 1e-9
"""Scheduling tolerance: a component is active at sample ``t`` when ``t >= start - 1e-9 s``."""


@dataclass(frozen=True)
class EncodingParameters:
    """Encoding depth and guard.

    Attributes
    ----------
    eps : float
        Encoding depth (0.15).  ``eps = 0`` makes the encoder and decoder exact identities.
    guard : float
        Bound on ``eps |xi|`` (0.5), in ``(0, 1)``.
    xi_bound : float
        Bound on ``|xi|`` on the attractor (2.3; the double scroll reaches about 2.26).
    allow_clipping_on_attractor : bool
        Accept ``guard / xi_bound < eps < 1 / xi_bound``, where the guard clips on the attractor.
    """

    eps: float = DEFAULT_EPS
    guard: float = GUARD
    xi_bound: float = XI_BOUND
    allow_clipping_on_attractor: bool = False

    def __post_init__(self):
        if not np.isfinite(self.eps) or self.eps < 0:
            raise EncodingError(f'encoding depth eps must be finite and >= 0, got {self.eps}')
        if not np.isfinite(self.guard) or not 0 < self.guard < 1:
            raise EncodingError(f'guard must lie in (0, 1) so 1 - guard > 0, got {self.guard}')
        if not np.isfinite(self.xi_bound) or self.xi_bound <= 0:
            raise EncodingError(f'xi_bound must be finite and > 0, got {self.xi_bound}')
        if self.eps * self.xi_bound >= 1.0:
            raise EncodingGuardError(
                f'eps = {self.eps:g} can never satisfy the guard on the attractor: '
                f'eps * |xi| reaches {self.eps * self.xi_bound:.3g} >= 1 for |xi| <= '
                f'{self.xi_bound:g}, so 1 + eps xi crosses zero; use eps < '
                f'{1.0 / self.xi_bound:.4g} (eps <= {self.eps_guard_free:.4g} keeps the guard '
                f'inactive on the attractor)')
        if self.eps > self.eps_guard_free and not self.allow_clipping_on_attractor:
            raise EncodingGuardError(
                f'eps = {self.eps:g} violates the guard eps |xi| <= {self.guard:g} on the '
                f'attractor (|xi| up to {self.xi_bound:g} gives {self.eps * self.xi_bound:.3g}); '
                f'use eps <= {self.eps_guard_free:.4g}, or pass '
                f'allow_clipping_on_attractor=True to clip xi there')

    @property
    def eps_guard_free(self) -> float:
        """Largest ``eps`` whose guard never clips on the attractor: ``guard / xi_bound``."""
        return self.guard / self.xi_bound

    @property
    def xi_limit(self) -> float:
        """Clip level ``guard / eps`` for ``xi`` (infinite for ``eps = 0``)."""
        return np.inf if self.eps == 0 else self.guard / self.eps


def _as_param_arrays(params):
    if isinstance(params, EncodingParameters):
        return np.float64(params.eps), np.float64(params.guard)
    params = list(params)
    if not params or not all(isinstance(p, EncodingParameters) for p in params):
        raise EncodingError('expected EncodingParameters or a non-empty sequence of them')
    return (np.array([p.eps for p in params]), np.array([p.guard for p in params]))


def guard_xi(xi: ArrayLike, eps: ArrayLike, guard: ArrayLike = GUARD):
    """Clip ``xi`` so that ``eps |xi| <= guard``; return ``(xi_used, active)``.

    ``active`` is True where the clip changed ``xi``.  ``eps = 0`` never clips.
    """
    xi = np.asarray(xi, dtype=float)
    eps = np.asarray(eps, dtype=float)
    with np.errstate(divide='ignore'):
        limit = np.where(eps > 0, np.asarray(guard, dtype=float) / np.where(eps > 0, eps, 1.0),
                         np.inf)
    active = np.abs(xi) > limit
    return np.clip(xi, -limit, limit), active


def encode(u_cmd: ArrayLike, xi_hat: ArrayLike, eps: ArrayLike, guard: ArrayLike = GUARD):
    """Encoder ``u_tx = (1 + eps xi_hat_g) u_cmd`` with ``xi_hat_g`` the guarded ``xi_hat``.

    Parameters
    ----------
    u_cmd : array (..., 3)
        The PD torque ``-K x_hat``, N m.
    xi_hat : array (...)
        The slave's copy of ``xi``.
    eps, guard : float or array (...)

    Returns
    -------
    u_tx : ndarray (..., 3), N m
    active : ndarray of bool (...), the guard clipped ``xi_hat``.
    """
    xi_used, active = guard_xi(xi_hat, eps, guard)
    factor = 1.0 + np.asarray(eps, dtype=float) * xi_used
    return factor[..., None] * np.asarray(u_cmd, dtype=float), active


def decode(u_received: ArrayLike, xi: ArrayLike, eps: ArrayLike, guard: ArrayLike = GUARD):
    """Decoder ``u_rx = u_received / (1 + eps xi_g)``; ``u_received = u_tx + u_a``.

    Returns ``(u_rx, active)`` like :func:`encode`.
    """
    xi_used, active = guard_xi(xi, eps, guard)
    factor = 1.0 + np.asarray(eps, dtype=float) * xi_used
    return np.asarray(u_received, dtype=float) / factor[..., None], active


class _Coder:
    def __init__(self,
                 params: EncodingParameters | Sequence[EncodingParameters] = EncodingParameters(),
                 start_time_s: float = 0.0, enabled: ArrayLike = True):
        if not np.isfinite(start_time_s) or start_time_s < 0:
            raise EncodingError(f'encoding start time must be finite and >= 0 s, got '
                                f'{start_time_s}')
        self.eps, self.guard = _as_param_arrays(params)
        self.enabled = np.broadcast_to(np.asarray(enabled, dtype=bool), np.shape(self.eps)).copy()
        self.start_time_s = float(start_time_s)
        self.guard_count = np.zeros(np.shape(self.eps), dtype=int)
        self.last_guard_active = np.zeros(np.shape(self.eps), dtype=bool)

    def is_active(self, t: float):
        """Encoding applies at sample ``t`` (per batch member)."""
        return self.enabled & (t >= self.start_time_s - TIME_TOLERANCE_S)

    def _apply(self, fn, u, xi, t):
        if self.eps.ndim == 0 and np.ndim(xi) == 0:
            return self._apply_one(fn, u, xi, t)
        active = self.is_active(t)
        eps = np.where(active, self.eps, 0.0)
        out, clipped = fn(u, xi, eps, self.guard)
        clipped = clipped & active
        self.last_guard_active = clipped
        self.guard_count = self.guard_count + clipped
        return out


    def _apply_one(self, fn, u, xi, t):
        """:meth:`_apply` for one coder and one ``xi`` on Python floats: the guard
        (:func:`guard_xi`) and the factor ``1 + eps xi_g`` formed as the array functions form
        them, applied to each torque component (numpy's per-call cost dominates at this size)."""
        active = bool(self.enabled) and t >= self.start_time_s - TIME_TOLERANCE_S
        eps = float(self.eps) if active else 0.0
        xi = float(xi)
        limit = float(self.guard) / eps if eps > 0 else math.inf
        clipped = abs(xi) > limit
        xi_used = min(max(xi, -limit), limit)
        factor = 1.0 + eps * xi_used
        u = np.asarray(u, dtype=float).tolist()
        out = np.array([c * factor for c in u] if fn is encode else [c / factor for c in u])
        clipped = np.bool_(clipped and active)
        self.last_guard_active = clipped
        self.guard_count = self.guard_count + clipped
        return out


class Encoder(_Coder):
    """Controller-side encoder with a schedule and a guard counter.

    Before ``start_time_s`` (both sides know it; chosen after sync acquisition) or when
    ``enabled`` is False the encoder is the identity (``eps`` treated as 0, bit-exact).
    ``guard_count`` counts the samples at which the guard clipped ``xi_hat``.
    """

    def encode(self, t: float, u_cmd: ArrayLike, xi_hat: ArrayLike) -> NDArray[np.float64]:
        """``u_tx`` at sample ``t``; see :func:`encode`."""
        return self._apply(encode, u_cmd, xi_hat, t)


class Decoder(_Coder):
    """Plant-side decoder with the same schedule as the encoder; counts guard clips of ``xi``."""

    def decode(self, t: float, u_received: ArrayLike, xi: ArrayLike) -> NDArray[np.float64]:
        """``u_rx`` at sample ``t``; see :func:`decode`."""
        return self._apply(decode, u_received, xi, t)
