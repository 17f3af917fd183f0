"""Scores of a secure-state-estimation run, computed from plain arrays (bag data or simulation).

* :func:`decoded_correct_fraction` - share of post-attack samples whose trusted subset
  ``sigma(k)`` excludes every attacked sensor (report: "decoded correctly").
* :func:`state_error_rms` - RMS of ``x_hat - x`` over a time window, **in degrees**: angle errors
  in deg, rate errors in deg/s (the internal SI rad and rad/s times ``180 / pi``).

Both are what ``spacecraft analyze --json`` reports as
``secure_estimation.decoded_correct_fraction`` and ``secure_estimation.state_error_rms``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spacecraft_nodes.errors import SSEMetricsError
from spacecraft_nodes.core.model import STATE_NAMES

__all__ = ['SSEMetricsError', 'decoded_correct_fraction', 'StateErrorRMS', 'state_error_rms',
           'post_attack_mask']


def post_attack_mask(t_s: ArrayLike, start_s: float, end_s: float | None = None
                     ) -> NDArray[np.bool_]:
    """Boolean mask of the samples with ``start_s <= t < end_s`` (``end_s=None``: to the end)."""
    t = np.asarray(t_s, dtype=float)
    if t.ndim != 1:
        raise SSEMetricsError(f't_s must be a 1-D array of sample times, got shape {t.shape}')
    if not np.isfinite(start_s):
        raise SSEMetricsError(f'the attack start must be a finite time, got {start_s}')
    mask = t >= start_s
    if end_s is not None:
        mask &= t < end_s
    return mask


def _membership(trusted_subsets, attacked: Sequence[int]) -> NDArray[np.bool_]:
    """``True`` where a sample's trusted subset contains no attacked sensor."""
    arr = None
    try:
        arr = np.asarray(trusted_subsets)
    except ValueError:       # ragged sequences of subsets
        arr = None
    if arr is not None and arr.ndim == 2 and arr.dtype == bool:
        n = arr.shape[1]
        for i in attacked:
            if not 1 <= i <= n:
                raise SSEMetricsError(f'attacked sensor {i} is outside 1..{n} of the '
                                      'trusted-subset mask')
        return ~np.any(arr[:, [i - 1 for i in attacked]], axis=1)
    attacked_set = set(attacked)
    return np.array([not (attacked_set & {int(s) for s in subset}) for subset in trusted_subsets],
                    dtype=bool)


def decoded_correct_fraction(t_s: ArrayLike, trusted_subsets: Iterable[Iterable[int]] | ArrayLike,
                             attacked_sensors: int | Sequence[int], attack_start_s: float,
                             attack_end_s: float | None = None) -> float:
    """Share of post-attack samples whose trusted subset ``sigma(k)`` excludes the attacked
    sensor(s).

    Parameters
    ----------
    t_s : array_like (K,)
        Sample times, s.
    trusted_subsets : sequence of K subsets of 1-based sensor numbers, or bool array (K, N)
        ``sigma(k)`` per sample (a membership mask: ``mask[k, i-1]`` is ``True`` when sensor
        ``i`` is trusted).
    attacked_sensors : int or sequence of int
        1-based numbers of the attacked sensors.
    attack_start_s, attack_end_s : float
        The attack window; samples with ``attack_start_s <= t < attack_end_s`` count.

    Returns
    -------
    float in [0, 1]

    Raises
    ------
    SSEMetricsError
        If lengths differ or no sample lies in the attack window.
    """
    attacked = (int(attacked_sensors),) if np.ndim(attacked_sensors) == 0 else \
        tuple(int(i) for i in attacked_sensors)
    if not attacked:
        raise SSEMetricsError('name at least one attacked sensor')
    mask = post_attack_mask(t_s, attack_start_s, attack_end_s)
    subsets = trusted_subsets if isinstance(trusted_subsets, np.ndarray) else list(trusted_subsets)
    if len(subsets) != mask.shape[0]:
        raise SSEMetricsError(f'{len(subsets)} trusted subsets for {mask.shape[0]} sample times')
    if not mask.any():
        raise SSEMetricsError(f'no sample lies in the attack window starting at {attack_start_s} s')
    clean = _membership(subsets, attacked)
    return float(np.mean(clean[mask]))


@dataclass(frozen=True)
class StateErrorRMS:
    """RMS estimation error over a window, degree-based.

    Attributes
    ----------
    per_state : dict
        ``{'p': deg/s, 'q': deg/s, 'r': deg/s, 'phi': deg, 'theta': deg, 'psi': deg}``.
    rates_deg_s : float
        ``sqrt(mean over samples and the three rates of e^2)``, deg/s.
    angles_deg : float
        Same over the three angles, deg.
    samples : int
        Number of samples in the window.
    """

    per_state: dict
    rates_deg_s: float
    angles_deg: float
    samples: int

    def to_dict(self) -> dict:
        return {'per_state': dict(self.per_state), 'rates_deg_s': self.rates_deg_s,
                'angles_deg': self.angles_deg, 'samples': self.samples,
                'units': {'rates': 'deg/s', 'angles': 'deg'}}


def state_error_rms(t_s: ArrayLike, x_true: ArrayLike, x_hat: ArrayLike,
                    start_s: float | None = None, end_s: float | None = None,
                    state_names: Sequence[str] = STATE_NAMES) -> StateErrorRMS:
    """RMS of ``x_hat - x_true`` (SI rad, rad/s in; deg, deg/s out) over ``start_s <= t < end_s``.

    The state order is ``[p, q, r, phi, theta, psi]``: the first half are rates, the second
    angles.  ``start_s=None`` uses every sample.

    Raises
    ------
    SSEMetricsError
        For mismatched shapes, non-finite data or an empty window.
    """
    t = np.asarray(t_s, dtype=float)
    x = np.asarray(x_true, dtype=float)
    xh = np.asarray(x_hat, dtype=float)
    n = len(state_names)
    if x.ndim != 2 or x.shape != xh.shape or x.shape[1] != n or t.shape != (x.shape[0],):
        raise SSEMetricsError(f'x_true and x_hat must both be (samples, {n}) with one time per '
                              f'sample; got t {t.shape}, x_true {x.shape}, x_hat {xh.shape}')
    if not (np.isfinite(x).all() and np.isfinite(xh).all()):
        raise SSEMetricsError('x_true and x_hat must be finite (no NaN or Inf)')
    mask = np.ones(t.shape, dtype=bool) if start_s is None else post_attack_mask(t, start_s, end_s)
    if not mask.any():
        raise SSEMetricsError(f'no sample lies in the window starting at {start_s} s')
    err_deg = np.degrees(xh[mask] - x[mask])
    per = np.sqrt(np.mean(err_deg**2, axis=0))
    half = n // 2
    return StateErrorRMS(
        per_state={name: float(v) for name, v in zip(state_names, per)},
        rates_deg_s=float(math.sqrt(np.mean(err_deg[:, :half] ** 2))),
        angles_deg=float(math.sqrt(np.mean(err_deg[:, half:] ** 2))),
        samples=int(mask.sum()))
