"""Closed-loop simulation with faults and the UIO, and the inertia-robustness sweep.

The loop is the discrete reference loop of the node graph
(:func:`~spacecraft_nodes.core.loop.simulate_discrete_loop`): plant ``x(k+1) = A_true x + B_true u`` (or the nonlinear
plant) with the true inertia ``I_true = (1 + delta) I_nom``; sensors ``y = C x + n + D_f a``
(noise and scheduled faults); the PD law on the *received, possibly faulty* measurement
``u = -K (C^+ y - x_ref)`` with ``K`` from the nominal inertia (report, "Output-feedback PD
controller"); and the UIO, built on the nominal model, hearing ``y`` and the torque command ``u``.

Sweep (report, "Robustness to inertia uncertainty")
---------------------------------------------------
For every ``delta`` the loop starts at rest, holds attitude until ``step_time_s`` (the observer
converges) and then slews ``step_deg`` on all three axes.  Because ``K`` scales with ``I_nom``
and ``B_true`` with ``1 / I_true``, the true loop per axis is ``s^2 + 2 zeta w s + w^2`` with
``w = w_n / sqrt(1 + delta)`` and ``zeta = zeta_n / sqrt(1 + delta)``: stable for every
``delta > -1``, less damped for ``delta > 0`` and more damped below zero.

The fault-free condition is exactly that run: the slew, with sensor noise, with no fault.  Two
runs per ``delta`` are made.  Noise-free, the residual is the model error alone: its
``max_k |r_i(k)|`` is the deterministic worst case.  With noise, the worst case is the maximum of
the statistic the detector thresholds (:func:`~spacecraft_nodes.core.detector.confirmed_residual`,
the smallest ``|r|`` of ``confirm_samples`` consecutive samples), so "below ``mu``" means "no
alarm"; the alarms of the run are counted as well.  The sweep also reports the error the
design-inertia reconstruction would carry (``a_hat`` on a channel isolated during the slew),
about ``|delta|`` times the slew.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from spacecraft_nodes.core.control import DAMPING_RATIO, NATURAL_FREQUENCY_RAD_S, closed_loop_matrix, pd_gains
from spacecraft_nodes.core.detector import DetectorEvent, confirmed_residual
from spacecraft_nodes.core.loop import reference_tick, simulate_discrete_loop
from spacecraft_nodes.fault_diagnosis.core.faults import FAULT_STREAM, FaultSchedule
from spacecraft_nodes.core.model import AttitudeModel, ModelError, spectral_radius
from spacecraft_nodes.core.noise import SensorNoise
from spacecraft_nodes.core.plant import make_plant
from spacecraft_nodes.core.rng import stream
from spacecraft_nodes.core.sensors import SensorSuite, sensor_suite
from spacecraft_nodes.core.step_metrics import step_metrics
from spacecraft_nodes.fault_diagnosis.core.uio import UIOParameters, UnknownInputObserver, channel_noise_sigma

__all__ = [
    'SWEEP_DELTAS', 'STEP_DEG', 'STEP_TIME_S', 'SWEEP_DURATION_S', 'SETTLING_BAND',
    'ClosedLoopRun', 'simulate_closed_loop', 'InertiaSweepConfig', 'InertiaCaseResult',
    'InertiaSweepResult', 'inertia_sweep',
]

SWEEP_DELTAS = tuple(float(d) for d in np.round(np.linspace(-0.6, 0.6, 13), 3))
STEP_DEG = 10.0
STEP_TIME_S = 20.0
SWEEP_DURATION_S = 150.0
SETTLING_BAND = 0.02


@dataclass(frozen=True)
class ClosedLoopRun:
    """Arrays of one closed-loop run, one row per sample (SI)."""

    time_s: NDArray
    x: NDArray
    """True state."""
    y: NDArray
    """Measurement fed to the controller and the UIO (with noise and faults)."""
    u: NDArray
    """Torque command (applied over the following sample)."""
    x_ref: NDArray
    a_true: NDArray
    """Injected fault per channel (ground truth)."""
    fault_active: NDArray
    x_hat: NDArray
    """Robust state estimate (UIO)."""
    x_hat_nominal: NDArray
    """Nominal-inertia state estimate (UIO)."""
    a_hat: NDArray
    residual: NDArray
    hypothesis: NDArray
    eta_hat: NDArray
    thresholds: NDArray
    events: tuple[DetectorEvent, ...]
    channel_names: tuple[str, ...]


def simulate_closed_loop(duration_s: float, *, delta: float = 0.0,
                         model: AttitudeModel = AttitudeModel(), suite: SensorSuite | None = None,
                         plant_model: str = 'linear', integration_substeps: int = 10,
                         schedule: FaultSchedule | None = None,
                         reference_rad: ArrayLike = (0.0, 0.0, 0.0), reference_time_s: float = 0.0,
                         noise_sigma: ArrayLike | None = None, noise: bool = True, seed: int = 0,
                         x0: ArrayLike | None = None, uio_params: UIOParameters = UIOParameters(),
                         uio_x0: ArrayLike | None = None, uio_x0_sigma: ArrayLike | None = None,
                         natural_frequency_rad_s: float = NATURAL_FREQUENCY_RAD_S,
                         damping_ratio: float = DAMPING_RATIO) -> ClosedLoopRun:
    """Simulate plant, sensors, faults, PD controller and UIO for ``duration_s``.

    The discrete reference loop (:func:`spacecraft_nodes.core.loop.simulate_discrete_loop`) with
    the fault schedule corrupting ``y(k) = C x(k) + n(k)`` and the UIO monitoring
    ``(y(k), u(k))``; ``u(k) = -K (C^+ y(k) - x_ref(k))`` acts on the faulty measurement.

    Parameters
    ----------
    duration_s : float
        Run length; ``round(duration_s / Ts)`` samples at ``t_k = k Ts``.
    delta : float
        Inertia error, ``I_true = (1 + delta) I_nom``; controller and UIO use ``I_nom``.
    model : AttitudeModel
        Nominal model.
    suite : SensorSuite, optional
        Default ``six``.
    plant_model : str
        ``'linear'`` or ``'nonlinear'`` truth (:func:`~spacecraft_nodes.core.plant.make_plant`).
    integration_substeps : int
        RK4 substeps per sample of the nonlinear plant.
    schedule : FaultSchedule, optional
    reference_rad, reference_time_s :
        Attitude reference ``(phi, theta, psi)`` applied from ``reference_time_s``.
    noise_sigma : array_like, optional
        Per-channel noise std (default :func:`~spacecraft_nodes.fault_diagnosis.core.uio.channel_noise_sigma`);
        also the UIO's noise model.
    noise : bool
        False for a noise-free run (the UIO still assumes ``noise_sigma``).
    seed : int
        Sensor noise from ``stream(seed, 'plant/sensor_noise')`` (the plant node's stream) and
        fault draws from ``stream(seed, FAULT_STREAM)``, so a faulty and a fault-free run share
        the same sensor noise.
    x0 : array_like (6,), optional
        Initial true state (default rest at zero).
    uio_x0, uio_x0_sigma : array_like, optional
        Initial state given to the UIO (default: it initialises from the first measurement).
    """
    if not delta > -1 or not math.isfinite(delta):
        raise ModelError(f'inertia error delta must be finite and > -1, got {delta}')
    suite = sensor_suite('six') if suite is None else suite
    sigma = channel_noise_sigma(suite) if noise_sigma is None else np.asarray(noise_sigma, dtype=float)
    Ts = model.sample_time_s
    plant = make_plant(plant_model, (1.0 + delta) * model.inertia, Ts, x0, integration_substeps)
    sensor_noise = SensorNoise(sigma, stream(seed, 'plant/sensor_noise'), noise)
    fault_rng = stream(seed, FAULT_STREAM)
    K = pd_gains(model.inertia, natural_frequency_rad_s, damping_ratio)
    n = int(round(duration_s / Ts))
    reference = np.asarray(reference_rad, dtype=float)
    if schedule is not None:
        schedule.reset()
    uio = UnknownInputObserver(model, suite, sigma, uio_params, uio_x0, uio_x0_sigma)
    p = suite.size
    out = {name: np.zeros((n, width)) for name, width in
           (('a_true', p), ('x_hat', 6), ('x_hat_nominal', 6), ('a_hat', p), ('residual', p),
            ('eta_hat', 3))}
    active = np.zeros((n, p), dtype=bool)
    hypothesis = np.zeros((n, p), dtype=bool)

    def apply_faults(k, t, y):
        y, active[k], out['a_true'][k] = schedule.apply(t, y, fault_rng)
        return y

    def run_uio(k, t, y, u):
        step = uio.step(y, u, t)
        for name in ('x_hat', 'x_hat_nominal', 'a_hat', 'residual', 'eta_hat'):
            out[name][k] = getattr(step, name)
        hypothesis[k] = step.hypothesis

    step_tick = reference_tick(np.arange(n) * Ts, reference_time_s)
    loop = simulate_discrete_loop(
        plant, suite.C, K, n, Ts, noise=sensor_noise,
        reference_by_tick={step_tick: reference} if step_tick < n else None,
        corrupt=apply_faults if schedule is not None else None, monitor=run_uio)
    return ClosedLoopRun(time_s=loop.t_s, x=loop.x, y=loop.y, u=loop.u, x_ref=loop.x_ref,
                         fault_active=active, hypothesis=hypothesis,
                         thresholds=uio.thresholds.copy(), events=tuple(uio.events),
                         channel_names=suite.channel_names, **out)


@dataclass(frozen=True)
class InertiaSweepConfig:
    """The sweep protocol (see the module docstring)."""

    deltas: tuple[float, ...] = SWEEP_DELTAS
    step_deg: float = STEP_DEG
    step_time_s: float = STEP_TIME_S
    duration_s: float = SWEEP_DURATION_S
    settling_band: float = SETTLING_BAND
    seed: int = 0

    def __post_init__(self):
        if not self.deltas or any(not (math.isfinite(d) and d > -1) for d in self.deltas):
            raise ModelError(f'deltas must be finite and > -1, got {self.deltas}')
        if not self.duration_s > self.step_time_s >= 0:
            raise ModelError('need 0 <= step_time_s < duration_s')


@dataclass(frozen=True)
class InertiaCaseResult:
    """Result for one ``delta`` (angles in rad, residuals in SI, one entry per channel)."""

    delta: float
    spectral_radius: float
    """Of the true closed loop ``A_d,true - B_d,true K``."""
    time_s: NDArray
    angles: NDArray
    """True attitude of the noise-free run, (n, 3)."""
    overshoot_pct: NDArray
    settling_time_s: NDArray
    """Per axis, s after the step; NaN if not settled."""
    worst_residual_noise_free: NDArray
    """``max_k |r(k)|`` without noise: the model error alone."""
    worst_residual: NDArray
    """With noise, ``max_k`` of the detector statistic (:func:`confirmed_residual`)."""
    peak_residual: NDArray
    """With noise, ``max_k |r(k)|`` of single samples (for information)."""
    worst_nominal_error_noise_free: NDArray
    """``max_k |y - C x_hat_nominal|`` without noise: the error ``a_hat`` would carry on a
    channel isolated during this run (the reconstruction assumes the design inertia)."""
    false_alarms: int
    eta_hat: NDArray
    """Robust effectiveness estimate at the end of the noisy run (truth ``-delta/(1+delta)``)."""

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0

    @property
    def settled(self) -> bool:
        return bool(np.all(np.isfinite(self.settling_time_s)))


@dataclass(frozen=True)
class InertiaSweepResult:
    """All cases of the sweep plus the thresholds ``mu`` they are judged against."""

    config: InertiaSweepConfig
    cases: tuple[InertiaCaseResult, ...]
    thresholds: NDArray
    channel_names: tuple[str, ...]
    units: tuple[str, ...]

    def _ratio(self, name: str) -> NDArray:
        return np.array([getattr(c, name) / self.thresholds for c in self.cases])

    @property
    def worst_ratio(self) -> float:
        """``max over delta and channel`` of worst residual (noisy, detector statistic) / ``mu``."""
        return float(self._ratio('worst_residual').max())

    @property
    def worst_ratio_noise_free(self) -> float:
        """``max over delta and channel`` of the noise-free residual / ``mu``."""
        return float(self._ratio('worst_residual_noise_free').max())

    @property
    def all_stable(self) -> bool:
        return all(c.stable for c in self.cases)

    @property
    def all_settled(self) -> bool:
        return all(c.settled for c in self.cases)

    def rows(self) -> list[dict]:
        """One plain dict per delta for a printed table or JSON (degree-based units)."""
        rows = []
        for c, noisy, clean, peak in zip(self.cases, self._ratio('worst_residual'),
                                         self._ratio('worst_residual_noise_free'),
                                         self._ratio('peak_residual')):
            rows.append(dict(
                delta_pct=round(100.0 * c.delta, 3),
                spectral_radius=c.spectral_radius, stable=c.stable, settled=c.settled,
                overshoot_pct=float(np.max(c.overshoot_pct)),
                settling_time_s=float(np.max(c.settling_time_s)),
                worst_residual_over_mu=float(noisy.max()),
                worst_residual_channel=self.channel_names[int(np.argmax(noisy))],
                worst_residual_over_mu_noise_free=float(clean.max()),
                peak_residual_over_mu=float(peak.max()),
                false_alarms=c.false_alarms,
                eta_hat=c.eta_hat.tolist(),
                nominal_error_deg=float(np.degrees(c.worst_nominal_error_noise_free.max())),
            ))
        return rows


def inertia_sweep(config: InertiaSweepConfig = InertiaSweepConfig(), *,
                  model: AttitudeModel = AttitudeModel(), suite: SensorSuite | None = None,
                  noise_sigma: ArrayLike | None = None, uio_params: UIOParameters = UIOParameters(),
                  progress: Callable[[int, int, float], None] | None = None) -> InertiaSweepResult:
    """Run the inertia sweep: step responses, stability, settling and worst residual per delta.

    Parameters
    ----------
    config : InertiaSweepConfig
    model, suite, noise_sigma, uio_params :
        As :func:`simulate_closed_loop`.
    progress : callable, optional
        ``progress(i, total, delta)`` after each delta (for a progress bar).

    Returns
    -------
    InertiaSweepResult
    """
    suite = sensor_suite('six') if suite is None else suite
    K = pd_gains(model.inertia)
    step = math.radians(config.step_deg) * np.ones(3)
    cases = []
    thresholds = None
    for i, delta in enumerate(config.deltas):
        clean, noisy = (simulate_closed_loop(
            config.duration_s, delta=delta, model=model, suite=suite, reference_rad=step,
            reference_time_s=config.step_time_s, noise_sigma=noise_sigma, noise=with_noise,
            seed=config.seed + i, uio_params=uio_params)
            for with_noise in (False, True))
        thresholds = clean.thresholds
        truth = AttitudeModel(tuple((1.0 + delta) * model.inertia), model.sample_time_s)
        metrics = [step_metrics(clean.time_s, clean.x[:, 3 + j], step[j], config.step_time_s,
                                config.settling_band, y0=0.0) for j in range(3)]
        nominal_error = clean.y - clean.x_hat_nominal @ suite.C.T
        cases.append(InertiaCaseResult(
            delta=float(delta),
            spectral_radius=spectral_radius(closed_loop_matrix(truth.A_d, truth.B_d, K)),
            time_s=clean.time_s, angles=clean.x[:, 3:].copy(),
            overshoot_pct=np.array([m.overshoot_pct for m in metrics]),
            settling_time_s=np.array([m.settling_s for m in metrics]),
            worst_residual_noise_free=np.max(np.abs(clean.residual), axis=0),
            worst_residual=np.max(confirmed_residual(noisy.residual,
                                                     uio_params.detector.confirm_samples), axis=0),
            peak_residual=np.max(np.abs(noisy.residual), axis=0),
            worst_nominal_error_noise_free=np.max(np.abs(nominal_error), axis=0),
            false_alarms=sum(e.kind == 'alarm' for e in noisy.events),
            eta_hat=noisy.eta_hat[-1].copy()))
        if progress is not None:
            progress(i + 1, len(config.deltas), float(delta))
    return InertiaSweepResult(config=config, cases=tuple(cases), thresholds=thresholds,
                              channel_names=suite.channel_names, units=suite.units)
