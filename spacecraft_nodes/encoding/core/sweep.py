"""Parameter sweeps of the encoding layer: encoding depth ``eps`` and attack magnitude ``r_a``.

Each sweep runs its members as one vectorised batch (:func:`.continuous_loop.simulate_batch`) and
returns plain data (numpy arrays and floats; ``to_dict()`` gives JSON-ready lists).

* :func:`sweep_epsilon` -- Lemma-1 attack against the encoded loop for each ``eps``: peak residual
  after the injection, detection delay (alarm latch minus injection), residual jump in decades and
  guard activity.  The peak residual grows linearly with ``eps`` (the residual is driven by
  ``u_a eps xi / (1 + eps xi)``); the detection delay falls with ``eps`` to one link period (the
  first sample after the injection; ``y_a`` and the plant deviation are both zero *at* ``t_s``).
* :func:`sweep_attack_magnitude` -- peak deviation of the target attitude angle from the
  un-attacked run against ``r_a``; the closed loop is linear in ``u_a`` and the decoder scales it
  by ``1 / (1 + eps xi)`` independent of ``r_a``, so the deviation is proportional to ``r_a``
  (input-to-state stability); the least-squares line and its R^2 are returned.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spacecraft_nodes.encoding.core.continuous_loop import ContinuousLoopConfig, LoopConfigError, ContinuousLoopResult, simulate_batch
from spacecraft_nodes.encoding.core.encoding import EncodingParameters
from spacecraft_nodes.encoding.core.metrics import residual_jump_decades
from spacecraft_nodes.encoding.core.stealthy_attack import StealthyAttackParameters

__all__ = [
    'DEFAULT_EPS_VALUES', 'DEFAULT_R_A_VALUES_N_M', 'FAST_DETECTION_S', 'EpsilonSweep',
    'AttackMagnitudeSweep', 'fit_line', 'sweep_attack_config', 'sweep_epsilon',
    'sweep_attack_magnitude',
]

DEFAULT_EPS_VALUES = (1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 0.01, 0.05, 0.1, 0.15, 0.2,
                      0.3, 0.4)
DEFAULT_R_A_VALUES_N_M = (0.25, 0.5, 1.0, 2.0, 4.0)
FAST_DETECTION_S = 0.05
"""Detection within this delay counts as fast (the issue's 0.05 s)."""
ATTACK_AFTER_ARMING_S = 0.5


def fit_line(x: ArrayLike, y: ArrayLike):
    """Least-squares ``y = slope x + intercept``; return ``(slope, intercept, r_squared)``.

    ``R^2 = 1 - SS_res / SS_tot`` (1 for a perfect fit; defined as 1 when ``y`` is constant and
    fitted exactly).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1 or x.size < 2:
        raise ValueError('fit_line needs two 1-D arrays of equal length >= 2')
    slope, intercept = np.polyfit(x, y, 1)
    ss_res = float(np.sum((y - (slope * x + intercept)) ** 2))
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else (1.0 if ss_res == 0 else 0.0)
    return float(slope), float(intercept), float(r2)


def sweep_attack_config(base: ContinuousLoopConfig | None = None,
                        attack: StealthyAttackParameters | None = None,
                        post_attack_s: float = 2.0) -> ContinuousLoopConfig:
    """The base configuration of a sweep: encoding on, the attack, horizon ``t_s + post_attack_s``.

    Without ``attack`` the default Lemma-1 attack (1 N m on pitch) starts 0.5 s after the detector
    is armed.
    """
    base = ContinuousLoopConfig() if base is None else base
    if attack is None:
        attack = StealthyAttackParameters(start_time_s=base.detector_armed_from_s
                                          + ATTACK_AFTER_ARMING_S)
    if not post_attack_s > 0:
        raise LoopConfigError(f'post_attack_s must be > 0 s, got {post_attack_s}')
    return replace(base, encoding_enabled=True, attack=attack,
                   duration_s=attack.start_time_s + post_attack_s)


def _as_dict(obj) -> dict:
    out = {}
    for k, v in vars(obj).items():
        if isinstance(v, np.ndarray):
            v = [None if (isinstance(e, float) and not np.isfinite(e)) else e for e in v.tolist()]
        elif isinstance(v, (np.floating, np.integer)):
            v = v.item()
        out[k] = v
    return out


@dataclass(frozen=True)
class EpsilonSweep:
    """Result of :func:`sweep_epsilon` (arrays aligned with ``eps``).

    Attributes
    ----------
    eps : (M,)
    peak_residual : (M,)  max ``||y - C x_hat||`` after the injection
    detection_delay_s : (M,)  alarm latch minus injection, NaN when never latched
    residual_jump_decades : (M,)  see :mod:`.encoding_metrics`
    encoder_guard_count, decoder_guard_count : (M,) samples at which the guard clipped
    within_guard : (M,) bool, ``eps <= guard / xi_bound`` (no clipping on the attractor)
    mu : (M,)  the detector threshold of each member
    eps_guard_free, link_period_s, attack_start_s, fast_detection_s : float
    """

    eps: NDArray
    peak_residual: NDArray
    detection_delay_s: NDArray
    residual_jump_decades: NDArray
    encoder_guard_count: NDArray
    decoder_guard_count: NDArray
    within_guard: NDArray
    mu: NDArray
    eps_guard_free: float
    link_period_s: float
    attack_start_s: float
    fast_detection_s: float = FAST_DETECTION_S

    @property
    def fast(self) -> NDArray:
        """Members detected within ``fast_detection_s``."""
        return np.nan_to_num(self.detection_delay_s, nan=np.inf) <= self.fast_detection_s

    @property
    def fast_region_eps_min(self) -> float:
        """Smallest ``eps`` from which every larger swept ``eps`` is fast (NaN if none)."""
        order = np.argsort(self.eps)
        fast = self.fast[order]
        if not fast[-1]:
            return float('nan')
        k = len(fast) - 1
        while k > 0 and fast[k - 1]:
            k -= 1
        return float(self.eps[order][k])

    def to_dict(self) -> dict:
        d = _as_dict(self)
        d['fast_region_eps_min'] = self.fast_region_eps_min
        return d


@dataclass(frozen=True)
class AttackMagnitudeSweep:
    """Result of :func:`sweep_attack_magnitude` (arrays aligned with ``r_a_n_m``).

    Attributes
    ----------
    r_a_n_m : (M,)
    peak_attitude_deviation_rad : (M,) max over time of |target angle - un-attacked angle|
    peak_estimate_deviation_rad : (M,) the same for the controller's (deceived) estimate
    detection_delay_s : (M,) NaN when never latched
    slope_rad_per_n_m, intercept_rad, r_squared : the least-squares line of the deviation
    target_axis : str or int; attack_start_s, duration_s : float
    """

    r_a_n_m: NDArray
    peak_attitude_deviation_rad: NDArray
    peak_estimate_deviation_rad: NDArray
    detection_delay_s: NDArray
    slope_rad_per_n_m: float
    intercept_rad: float
    r_squared: float
    target_axis: str | int
    attack_start_s: float
    duration_s: float

    def to_dict(self) -> dict:
        return _as_dict(self)


def sweep_epsilon(eps_values: ArrayLike = DEFAULT_EPS_VALUES,
                  base: ContinuousLoopConfig | None = None,
                  attack: StealthyAttackParameters | None = None,
                  post_attack_s: float = 2.0, jump_post_window_s: float = 0.5) -> EpsilonSweep:
    """Peak residual and detection delay against the encoding depth ``eps``.

    Members beyond the guard-free depth (``eps > guard / xi_bound``) run with
    ``allow_clipping_on_attractor=True`` and report their guard counts; ``eps`` at or beyond
    ``1 / xi_bound`` raises :class:`~.encoding.EncodingGuardError`.
    """
    cfg = sweep_attack_config(base, attack, post_attack_s)
    eps_values = np.asarray(eps_values, dtype=float).ravel()
    if eps_values.size == 0:
        raise LoopConfigError('sweep_epsilon needs at least one eps value')
    enc = cfg.encoding
    members = [replace(cfg, encoding=EncodingParameters(
        eps=float(e), guard=enc.guard, xi_bound=enc.xi_bound,
        allow_clipping_on_attractor=True)) for e in eps_values]
    result = simulate_batch(members)
    t_s = cfg.attack.start_time_s
    post = result.t >= t_s - 1e-9
    peak = result.residual[post].max(axis=0)
    jumps = np.array([residual_jump_decades(result.t, result.residual[:, i], t_s,
                                            post_window_s=jump_post_window_s,
                                            y=result.y[:, i]) for i in range(len(members))])
    return EpsilonSweep(
        eps=eps_values, peak_residual=peak, detection_delay_s=result.alarm_time_s - t_s,
        residual_jump_decades=jumps, encoder_guard_count=result.encoder_guard_count,
        decoder_guard_count=result.decoder_guard_count,
        within_guard=eps_values <= enc.eps_guard_free + 1e-15, mu=result.mu,
        eps_guard_free=enc.eps_guard_free, link_period_s=cfg.link_period_s, attack_start_s=t_s)


def sweep_attack_magnitude(r_a_values_n_m: ArrayLike = DEFAULT_R_A_VALUES_N_M,
                           base: ContinuousLoopConfig | None = None,
                           attack: StealthyAttackParameters | None = None,
                           post_attack_s: float = 20.0) -> AttackMagnitudeSweep:
    """Peak attitude deviation against ``r_a`` with the encoding on; linear fit and R^2.

    The batch holds one un-attacked reference member plus one member per ``r_a``; the deviation is
    taken on the target axis' angle against the reference.
    """
    cfg = sweep_attack_config(base, attack, post_attack_s)
    r_a = np.asarray(r_a_values_n_m, dtype=float).ravel()
    if r_a.size < 2:
        raise LoopConfigError('sweep_attack_magnitude needs at least two r_a values')
    members = [replace(cfg, attack=None)] + [replace(cfg, attack=replace(cfg.attack,
                                                                         r_a_n_m=float(v)))
                                             for v in r_a]
    result: ContinuousLoopResult = simulate_batch(members)
    angle = 3 + cfg.attack.axis_index
    ref_x = result.x[:, 0, angle]
    ref_xh = result.x_hat[:, 0, angle]
    dev = np.max(np.abs(result.x[:, 1:, angle] - ref_x[:, None]), axis=0)
    dev_hat = np.max(np.abs(result.x_hat[:, 1:, angle] - ref_xh[:, None]), axis=0)
    slope, intercept, r2 = fit_line(r_a, dev)
    return AttackMagnitudeSweep(
        r_a_n_m=r_a, peak_attitude_deviation_rad=dev, peak_estimate_deviation_rad=dev_hat,
        detection_delay_s=result.alarm_time_s[1:] - cfg.attack.start_time_s,
        slope_rad_per_n_m=slope, intercept_rad=intercept, r_squared=r2,
        target_axis=cfg.attack.target_axis, attack_start_s=cfg.attack.start_time_s,
        duration_s=cfg.duration_s)
