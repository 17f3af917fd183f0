"""Residual-to-alarm detector: per-channel thresholds, confirmation, isolation, latching, clearing.

One detector for every layer: the fault-diagnosis layer judges the UIO residual with the
``k sigma`` rule, the encoding layer the observer residual ``||y - C x_hat||`` with the calibrated
``mu`` rule (:class:`CalibratedThreshold`, :meth:`Detector.calibrated`).

Threshold rule
--------------
Each channel ``i`` gets a threshold derived from the noise statistics of its residual::

    mu_i = max(k_sigma * sigma_i, floor_i)

``sigma_i`` is the standard deviation of the fault-free residual on channel ``i``: for the UIO it
equals the sensor noise (the innovation variance is ``R + C P C^T`` and ``P << R`` once the
observer has converged), or it is measured from a fault-free record with :func:`robust_sigma`.
The optional absolute ``floor_i`` keeps ``mu_i`` from collapsing to zero for a channel whose
noise is zero or underestimated (a noise-free simulation, a quantised sensor), where the bare
``k sigma`` rule would alarm on rounding error.

Confirmation
------------
A channel alarms after ``confirm_samples`` consecutive samples with ``|r_i| > mu_i``.  For
Gaussian residual noise the per-sample exceedance probability is ``p = P(|n| > k sigma) =
erfc(k / sqrt 2)``; with ``m`` required consecutive exceedances a false alarm starts on a given
sample with probability ``~ p^m``.  The defaults ``k_sigma = 4``, ``m = 2`` give ``p = 6.3e-5``
and, over 10 min at 10 Hz on six channels (36 000 channel-samples), an expected
``36 000 * p^2 = 1.4e-4`` false alarms, against ``2.3`` with ``m = 1`` at the same ``k``;
``k = 5``, ``m = 1`` would give ``0.02``.  The cost is at most ``m - 1 = 1`` sample (0.1 s) of
detection delay: a 0.3 deg/s bias on a 0.05 deg/s gyro is 6 sigma, it exceeds ``4 sigma`` on a
sample with probability ``P(z > -2) = 0.977``.  :func:`false_alarm_rate` evaluates the formula.

Isolation, latching and clearing
--------------------------------
Channels alarm independently; the faulty channel(s) are those whose alarm is active
(:attr:`Detector.isolated`).  An active alarm is held while the residual is above ``mu`` and is
released only after the residual has stayed at or below ``mu`` for ``clear_hold_s`` (a
``'cleared'`` event); with the default 2 s a healthy residual stays below ``4 sigma`` for the
20 samples with probability 0.9987, and an intermittent fault whose off-phase is shorter than
the hold keeps a single alarm.  :attr:`Detector.latched` remembers every channel that has ever
alarmed until :meth:`Detector.reset`.

A NaN residual entry means "no sample for this channel now" and leaves that channel's counters
unchanged; an infinite entry is an error.

Calibrated threshold (the mu rule)
----------------------------------
For a residual whose fault-free level is not known beforehand but sits at a floor (the
continuous-time observer's residual sits at the float64 floor without attack), the threshold is
calibrated in a trusted window ``[calibration_start_s, calibration_start_s +
calibration_window_s)``::

    mu = max(mu_factor * floor, mu_min),   floor = max r  over the window

(or a fixed ``mu``).  The detector is armed at the end of the window (no alarm before), alarms on
the first ``r > mu`` (``confirm_samples = 1``) and never clears (``clear_hold_s = inf``): the
alarm latches.  ``mu_factor = 1e3`` puts ``mu`` three decades above the floor; ``mu_min = 1e-10``
is far above float64 rounding of the residual (``2.2e-16 |y|``) for measurements up to 1e5.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from spacecraft_nodes.errors import DetectorError

__all__ = [
    'K_SIGMA', 'CONFIRM_SAMPLES', 'CLEAR_HOLD_S', 'DetectorError', 'DetectorParameters',
    'CalibratedThreshold',
    'DetectorEvent', 'Detector', 'thresholds_from_noise', 'robust_sigma', 'false_alarm_rate',
    'confirmed_residual',
]

K_SIGMA = 4.0
CONFIRM_SAMPLES = 2
CLEAR_HOLD_S = 2.0
_TIME_TOLERANCE_S = 1e-9
_MAD_TO_SIGMA = 1.482602218505602  # 1 / Phi^-1(3/4): MAD of N(0, s^2) is s / 1.4826


@dataclass(frozen=True)
class DetectorParameters:
    """Tuning of :class:`Detector` (see the module docstring for the rule and the numbers).

    Attributes
    ----------
    k_sigma : float
        Threshold in residual standard deviations, ``mu_i = k_sigma * sigma_i``.
    confirm_samples : int
        Consecutive samples above ``mu`` before an alarm (1 = alarm on the first exceedance).
    clear_hold_s : float
        Time the residual must stay at or below ``mu`` before an alarm clears, s (``inf``: an
        alarm never clears).
    floor : float or sequence of float or None
        Absolute lower bound on ``mu`` per channel (SI), or None for no floor.
    """

    k_sigma: float = K_SIGMA
    confirm_samples: int = CONFIRM_SAMPLES
    clear_hold_s: float = CLEAR_HOLD_S
    floor: float | Sequence[float] | None = None

    def __post_init__(self):
        if not (math.isfinite(self.k_sigma) and self.k_sigma > 0):
            raise DetectorError(f'k_sigma must be finite and > 0, got {self.k_sigma}')
        if isinstance(self.confirm_samples, bool) or int(self.confirm_samples) != self.confirm_samples \
                or self.confirm_samples < 1:
            raise DetectorError(f'confirm_samples must be an integer >= 1, got {self.confirm_samples}')
        if math.isnan(self.clear_hold_s) or self.clear_hold_s < 0:
            raise DetectorError(f'clear_hold_s must be >= 0 s (inf: never clear), got {self.clear_hold_s}')


@dataclass(frozen=True)
class CalibratedThreshold:
    """The mu rule (module docstring, "Calibrated threshold").

    Attributes
    ----------
    mu : float or None
        Fixed threshold; ``None`` calibrates it.
    mu_factor : float
        Threshold above the calibrated floor (>= 1).
    mu_min : float
        Lower bound on ``mu`` (> 0).
    calibration_start_s : float or None
        Start of the trusted window, s; ``None``: the start given to :meth:`Detector.calibrated`.
    calibration_window_s : float
        Length of the window, s; the detector is armed at its end.
    """

    mu: float | None = None
    mu_factor: float = 1e3
    mu_min: float = 1e-10
    calibration_start_s: float | None = None
    calibration_window_s: float = 0.5

    def __post_init__(self):
        if self.mu is not None and not (math.isfinite(self.mu) and self.mu > 0):
            raise DetectorError(f'mu must be finite and > 0, got {self.mu}')
        if not (math.isfinite(self.mu_factor) and self.mu_factor >= 1):
            raise DetectorError(f'mu_factor must be finite and >= 1, got {self.mu_factor}')
        if not (math.isfinite(self.mu_min) and self.mu_min > 0):
            raise DetectorError(f'mu_min must be finite and > 0, got {self.mu_min}')
        if self.calibration_start_s is not None and not (math.isfinite(self.calibration_start_s)
                                                         and self.calibration_start_s >= 0):
            raise DetectorError(f'calibration start must be >= 0 s, got {self.calibration_start_s}')
        if not (math.isfinite(self.calibration_window_s) and self.calibration_window_s > 0):
            raise DetectorError(f'calibration window must be > 0 s, got {self.calibration_window_s}')


def thresholds_from_noise(sigma: ArrayLike, k_sigma: float = K_SIGMA,
                          floor: float | ArrayLike | None = None) -> NDArray[np.float64]:
    """Per-channel thresholds ``mu_i = max(k_sigma * sigma_i, floor_i)``.

    Parameters
    ----------
    sigma : array_like, shape (N,)
        Fault-free residual standard deviation per channel, SI, ``>= 0``.
    k_sigma : float
    floor : float or array_like or None
        Absolute floor per channel (SI).

    Raises
    ------
    DetectorError
        For a negative or non-finite sigma or floor, or a threshold that ends up zero.
    """
    sigma = np.atleast_1d(np.asarray(sigma, dtype=float))
    if sigma.ndim != 1 or not np.all(np.isfinite(sigma)) or np.any(sigma < 0):
        raise DetectorError(f'sigma must be a vector of finite values >= 0, got {sigma.tolist()}')
    mu = k_sigma * sigma
    if floor is not None:
        floor = np.broadcast_to(np.asarray(floor, dtype=float), sigma.shape)
        if not np.all(np.isfinite(floor)) or np.any(floor < 0):
            raise DetectorError(f'floor must be finite and >= 0, got {floor.tolist()}')
        mu = np.maximum(mu, floor)
    if np.any(mu <= 0):
        raise DetectorError('a threshold is zero: give a positive sigma or a floor for channel(s) '
                            f'{np.flatnonzero(mu <= 0).tolist()}')
    return mu


def robust_sigma(residuals: ArrayLike) -> NDArray[np.float64]:
    """Per-channel noise standard deviation of a fault-free residual record, from the MAD.

    ``sigma = 1.4826 * median(|r - median(r)|)``, insensitive to a few outliers.  NaN samples
    are ignored.

    Parameters
    ----------
    residuals : array_like, shape (n_samples, N)
    """
    r = np.asarray(residuals, dtype=float)
    if r.ndim != 2 or r.shape[0] < 2:
        raise DetectorError(f'residuals must have shape (n_samples >= 2, N), got {r.shape}')
    med = np.nanmedian(r, axis=0)
    return _MAD_TO_SIGMA * np.nanmedian(np.abs(r - med), axis=0)


def false_alarm_rate(k_sigma: float = K_SIGMA, confirm_samples: int = CONFIRM_SAMPLES,
                     n_samples: int = 6000, n_channels: int = 6) -> float:
    """Expected number of false alarms for white Gaussian residuals.

    ``n_samples * n_channels * p^m`` with ``p = erfc(k_sigma / sqrt 2)`` (a run of ``m``
    consecutive exceedances starting on a sample; an upper bound on the alarm count).
    """
    p = math.erfc(k_sigma / math.sqrt(2.0))
    return n_samples * n_channels * p**confirm_samples


def confirmed_residual(residuals: ArrayLike, confirm_samples: int = CONFIRM_SAMPLES) -> NDArray[np.float64]:
    """The statistic the detector compares with ``mu``: ``c_i(k) = min_{j < m} |r_i(k - j)|``.

    A channel starts an alarm exactly when ``c_i(k) > mu_i`` (``m = confirm_samples``), so
    ``max_k c_i(k)`` is the worst fault-free residual "as the detector sees it".  The first
    ``m - 1`` rows use the samples available.

    Parameters
    ----------
    residuals : array_like, shape (n_samples, N)
    """
    r = np.abs(np.asarray(residuals, dtype=float))
    if r.ndim != 2:
        raise DetectorError(f'residuals must have shape (n_samples, N), got {r.shape}')
    out = r.copy()
    for j in range(1, int(confirm_samples)):
        out[j:] = np.minimum(out[j:], r[:-j])
    return out


@dataclass(frozen=True)
class DetectorEvent:
    """An alarm raised or cleared on one channel.

    Attributes
    ----------
    t_s : float
        Time of the sample that completed the decision, s.
    channel : int
        0-based channel index.
    channel_name : str
    kind : str
        ``'alarm'`` or ``'cleared'``.
    residual : float
        Residual on the channel at ``t_s``, SI.
    threshold : float
        ``mu`` of the channel, SI.
    onset_s : float
        For an alarm, the first sample of the confirming run of exceedances; for a clear, the
        first sample of the quiet period.
    """

    t_s: float
    channel: int
    channel_name: str
    kind: str
    residual: float
    threshold: float
    onset_s: float

    def as_dict(self) -> dict:
        """Plain mapping for messages and JSON."""
        return dict(t_s=self.t_s, channel=self.channel, channel_name=self.channel_name,
                    kind=self.kind, residual=self.residual, threshold=self.threshold,
                    onset_s=self.onset_s)


class Detector:
    """Per-channel threshold detector with confirmation, isolation, latching and clearing.

    Parameters
    ----------
    thresholds : array_like, shape (N,)
        ``mu`` per channel, SI (see :func:`thresholds_from_noise`).
    params : DetectorParameters
        Only ``confirm_samples`` and ``clear_hold_s`` are used here (``k_sigma`` and ``floor``
        enter through the thresholds; use :meth:`from_noise`).
    channel_names : sequence of str, optional

    Example
    -------
    >>> det = Detector.from_noise([0.1, 0.1])
    >>> det.update(0.0, [1.0, 0.0]), det.update(0.1, [1.0, 0.0])[0].kind
    ([], 'alarm')
    >>> det.isolated
    (0,)
    """

    def __init__(self, thresholds: ArrayLike, params: DetectorParameters = DetectorParameters(),
                 channel_names: Sequence[str] | None = None):
        mu = np.atleast_1d(np.asarray(thresholds, dtype=float))
        if mu.ndim != 1 or not np.all(np.isfinite(mu)) or np.any(mu <= 0):
            raise DetectorError(f'thresholds must be a vector of finite values > 0, got {mu.tolist()}')
        self.thresholds = mu
        self.thresholds.setflags(write=False)
        self.params = params
        n = mu.size
        names = tuple(channel_names) if channel_names is not None else tuple(str(i) for i in range(n))
        if len(names) != n:
            raise DetectorError(f'{len(names)} channel names for {n} thresholds')
        self.channel_names = names
        self.rule: CalibratedThreshold | None = None
        self.reset()

    @classmethod
    def calibrated(cls, rule: CalibratedThreshold, n_channels: int = 1,
                   calibration_start_s: float = 0.0,
                   channel_names: Sequence[str] | None = None) -> 'Detector':
        """Detector with the mu rule: ``confirm_samples = 1``, never clears (latches).

        ``calibration_start_s`` is used when ``rule.calibration_start_s`` is None.  Until armed,
        :attr:`thresholds` is NaN (or the fixed ``mu``).
        """
        det = cls(np.ones(int(n_channels)), DetectorParameters(confirm_samples=1,
                                                               clear_hold_s=math.inf),
                  channel_names)
        det.rule = rule
        start = rule.calibration_start_s if rule.calibration_start_s is not None \
            else calibration_start_s
        det.calibration_start_s = float(start)
        det.armed_from_s = det.calibration_start_s + rule.calibration_window_s
        det.reset()
        return det

    @classmethod
    def from_noise(cls, sigma: ArrayLike, params: DetectorParameters = DetectorParameters(),
                   channel_names: Sequence[str] | None = None) -> 'Detector':
        """Detector with ``mu_i = max(params.k_sigma * sigma_i, params.floor_i)``."""
        return cls(thresholds_from_noise(sigma, params.k_sigma, params.floor), params, channel_names)

    @property
    def size(self) -> int:
        return self.thresholds.size

    def reset(self) -> None:
        """Clear every counter, alarm and latch (start of a run)."""
        n = self.thresholds.size
        self._over = np.zeros(n, dtype=int)
        self._over_since = np.full(n, np.nan)
        self._quiet_since = np.full(n, np.nan)
        self._active = np.zeros(n, dtype=bool)
        self._latched = np.zeros(n, dtype=bool)
        self._last_t = -math.inf
        self.alarm_time_s = np.full(n, np.nan)
        if self.rule is not None:
            self.floor = np.zeros(n)
            mu = np.nan if self.rule.mu is None else self.rule.mu
            self.thresholds = np.full(n, mu)

    def armed(self, t_s: float) -> bool:
        """The mu rule's window has ended (always True for the ``k sigma`` rule)."""
        return self.rule is None or t_s >= self.armed_from_s - _TIME_TOLERANCE_S

    @property
    def active(self) -> NDArray[np.bool_]:
        """Channels whose alarm is currently raised (a copy)."""
        return self._active.copy()

    @property
    def latched(self) -> NDArray[np.bool_]:
        """Channels that have alarmed at least once since :meth:`reset` (a copy)."""
        return self._latched.copy()

    @property
    def confirming(self) -> NDArray[np.bool_]:
        """Channels over their threshold on a run that has not (yet) completed the confirmation."""
        return (self._over > 0) & ~self._active

    @property
    def isolated(self) -> tuple[int, ...]:
        """0-based indices of the channels isolated as faulty now (active alarms)."""
        return tuple(int(i) for i in np.flatnonzero(self._active))

    @property
    def isolated_names(self) -> tuple[str, ...]:
        return tuple(self.channel_names[i] for i in self.isolated)

    def update(self, t_s: float, residual: ArrayLike) -> list[DetectorEvent]:
        """Process the residual of the sample at ``t_s`` and return the events it triggers.

        Parameters
        ----------
        t_s : float
            Sample time, s; must not decrease between calls.
        residual : array_like, shape (N,)
            Residual per channel, SI; NaN = no sample on that channel.

        Returns
        -------
        list of DetectorEvent
            ``'alarm'`` events for channels that completed their confirmation on this sample and
            ``'cleared'`` events for channels whose quiet hold ended on it.
        """
        t = float(t_s)
        if not math.isfinite(t):
            raise DetectorError(f'sample time must be finite, got {t_s!r}')
        if t < self._last_t - _TIME_TOLERANCE_S:
            raise DetectorError(f'sample time went backwards: {t} s after {self._last_t} s')
        self._last_t = t
        r = np.asarray(residual, dtype=float)
        if self.rule is not None:
            r = np.broadcast_to(r, self.thresholds.shape)
            if not self.armed(t):
                if t >= self.calibration_start_s - _TIME_TOLERANCE_S:
                    self.floor = np.fmax(self.floor, r)
                return []
            if self.rule.mu is None and np.all(np.isnan(self.thresholds)):
                self.thresholds = np.maximum(self.rule.mu_factor * self.floor, self.rule.mu_min)
        if r.shape != self.thresholds.shape:
            raise DetectorError(f'residual must have shape {self.thresholds.shape}, got {r.shape}')
        if np.any(np.isinf(r)):
            raise DetectorError(f'residual has an infinite entry on channel(s) '
                                f'{np.flatnonzero(np.isinf(r)).tolist()}')
        present = ~np.isnan(r)
        over = np.abs(r) > self.thresholds  # False where r is NaN
        quiet = present & ~over
        self._over = np.where(quiet, 0, self._over + over)
        self._over_since[quiet] = np.nan
        self._over_since[over & np.isnan(self._over_since)] = t
        self._quiet_since[over] = np.nan
        self._quiet_since[quiet & np.isnan(self._quiet_since)] = t

        events = []
        raise_now = ~self._active & (self._over >= self.params.confirm_samples)
        clear_now = self._active & quiet & \
            (t - self._quiet_since >= self.params.clear_hold_s - _TIME_TOLERANCE_S)
        for i in np.flatnonzero(raise_now | clear_now):
            alarm = bool(raise_now[i])
            events.append(DetectorEvent(
                t_s=t, channel=int(i), channel_name=self.channel_names[i],
                kind='alarm' if alarm else 'cleared', residual=float(r[i]),
                threshold=float(self.thresholds[i]),
                onset_s=float(self._over_since[i] if alarm else self._quiet_since[i])))
        self._active = (self._active | raise_now) & ~clear_now
        self._latched |= raise_now
        self.alarm_time_s = np.where(raise_now & np.isnan(self.alarm_time_s), t, self.alarm_time_s)
        return events
