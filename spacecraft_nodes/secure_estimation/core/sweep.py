"""Deterministic closed loop with the secure state estimator, and the bias sweep.

Closed loop (the discrete reference loop :func:`~spacecraft_nodes.core.loop.simulate_discrete_loop`
with the attack schedule corrupting ``y`` and the estimator in the loop; noise free; report, "A
deterministic bias sweep")::

    x(k+1) = A_d x(k) + B_d u(k)                       plant, model.AttitudeModel (Ts = 0.1 s)
    y(k)   = C x(k) + a(k)                             suite C, attacks from a SensorAttackSchedule
    x_hat(k) = secure estimate from y(k) and u(k-1)    SecureStateEstimator (current-estimator form)
    u(k)   = -K (x_hat(k) - x_ref)                     inertia-scaled PD gain, control.pd_gains

The controller acts on the *secure estimate* (the point of the estimator: a decoder that is fooled
steers the real spacecraft off the reference), and every metric judges ``x_hat`` against the true
plant state ``x``, never against the received measurement.

The sweep (:func:`sweep_sse_bias`) applies a constant bias from ``attack_start_s`` on one channel
for a list of magnitudes and reports, per run, the share of post-attack samples whose trusted
subset ``sigma(k)`` excludes the attacked sensor and the RMS estimation error (deg, deg/s),
beside what the observability analysis predicts for that sensor.  The default cases
(:func:`default_sweep_cases`) are the report's: rate-gyro biases on the six-sensor suite, a
roll-angle bias on the six, nine and compact suites, and a summation-sensor bias on nine.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from typing import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from spacecraft_nodes.errors import SweepError
from spacecraft_nodes.core.control import DAMPING_RATIO, NATURAL_FREQUENCY_RAD_S, pd_gains
from spacecraft_nodes.core.loop import simulate_discrete_loop
from spacecraft_nodes.core.model import AttitudeModel
from spacecraft_nodes.core.plant import LinearPlant
from spacecraft_nodes.secure_estimation.core.secure_estimator import ObserverDesign, SecureStateEstimator
from spacecraft_nodes.secure_estimation.core.sensor_attacks import BiasAttack, SensorAttack, SensorAttackSchedule
from spacecraft_nodes.core.sensors import SensorSuite, degree_unit, sensor_suite
from spacecraft_nodes.secure_estimation.core.metrics import decoded_correct_fraction, state_error_rms

__all__ = [
    'SweepError', 'SecureLoopConfig', 'SecureLoopResult', 'simulate_secure_loop', 'SweepCase',
    'default_sweep_cases', 'SSEBiasSweepConfig', 'SweepRow', 'SSESweepResult', 'sweep_sse_bias',
    'RATE_MAGNITUDES_DEG_S', 'ANGLE_MAGNITUDES_DEG',
]

RATE_MAGNITUDES_DEG_S = (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0)
ANGLE_MAGNITUDES_DEG = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 45.0, 90.0)


@dataclass(frozen=True)
class SecureLoopConfig:
    """Settings of one deterministic closed-loop run.

    Attributes
    ----------
    duration_s : float
        Simulated time (s); samples at ``k Ts`` for ``k Ts < duration_s``.
    attack_start_s : float
        Onset of the sweep's bias (s); metrics count samples from here.
    initial_attitude_deg, initial_rate_deg_s : tuple of 3 floats
        True initial state ``x(0)`` (deg, deg/s).
    reference_attitude_deg : tuple of 3 floats
        Attitude set-point ``x_ref`` (deg); reference rates are zero.
    initial_estimate_deg : tuple of 6 floats or None
        Common observer start ``x_hat(0)`` as ``(p, q, r [deg/s], phi, theta, psi [deg])``;
        ``None`` starts at zero (the estimator does not know the initial attitude).
    attacks : int
        Attack budget ``M`` of the estimator.
    design : ObserverDesign
        Observer gains.
    natural_frequency_rad_s, damping_ratio : float
        PD controller design.
    """

    duration_s: float = 120.0
    attack_start_s: float = 40.0
    initial_attitude_deg: tuple[float, float, float] = (5.0, -3.0, 2.0)
    initial_rate_deg_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    reference_attitude_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    initial_estimate_deg: tuple[float, ...] | None = None
    attacks: int = 1
    design: ObserverDesign = field(default_factory=ObserverDesign)
    natural_frequency_rad_s: float = NATURAL_FREQUENCY_RAD_S
    damping_ratio: float = DAMPING_RATIO

    def __post_init__(self):
        if not (np.isfinite(self.duration_s) and self.duration_s > 0):
            raise SweepError(f'duration_s must be finite and > 0, got {self.duration_s}')
        if not (np.isfinite(self.attack_start_s) and 0 <= self.attack_start_s < self.duration_s):
            raise SweepError(f'attack_start_s must lie in [0, duration_s = {self.duration_s}), got '
                             f'{self.attack_start_s}')
        for name in ('initial_attitude_deg', 'initial_rate_deg_s', 'reference_attitude_deg'):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (3,) or not np.isfinite(value).all():
                raise SweepError(f'{name} must be 3 finite numbers, got {getattr(self, name)}')
        if self.initial_estimate_deg is not None:
            value = np.asarray(self.initial_estimate_deg, dtype=float)
            if value.shape != (6,) or not np.isfinite(value).all():
                raise SweepError('initial_estimate_deg must be 6 finite numbers (p, q, r in deg/s,'
                                 f' phi, theta, psi in deg), got {self.initial_estimate_deg}')


@dataclass
class SecureLoopResult:
    """Arrays of one closed-loop run (SI units: rad, rad/s, N m).

    Attributes
    ----------
    suite : str
    channel_names, units : tuple of str
    C : ndarray (N, 6)
    t_s : ndarray (K,)
    x_true, x_hat : ndarray (K, 6)
    y : ndarray (K, N)
        Received (attacked) measurement.
    a : ndarray (K, N)
        True attack signal.
    u : ndarray (K, 3)
    sigma_index : ndarray (K,) of int
        Index of ``sigma(k)`` in ``subsets``.
    pi : ndarray (K, n_subsets)
    ambiguous : ndarray (K,) of bool
        The minimum of ``pi`` was a tie (``SecureEstimate.ambiguous``).
    subsets, excluded : tuple of tuple of int
        Candidate ``S`` and the sensors each leaves out (1-based).
    attacked_sensors : tuple of int
    attack_start_s : float
    """

    suite: str
    channel_names: tuple[str, ...]
    units: tuple[str, ...]
    C: NDArray[np.float64]
    t_s: NDArray[np.float64]
    x_true: NDArray[np.float64]
    x_hat: NDArray[np.float64]
    y: NDArray[np.float64]
    a: NDArray[np.float64]
    u: NDArray[np.float64]
    sigma_index: NDArray[np.intp]
    pi: NDArray[np.float64]
    ambiguous: NDArray[np.bool_]
    subsets: tuple[tuple[int, ...], ...]
    excluded: tuple[tuple[int, ...], ...]
    attacked_sensors: tuple[int, ...]
    attack_start_s: float

    @property
    def subset_labels(self) -> tuple[str, ...]:
        return tuple('excl. ' + ','.join(map(str, ex)) for ex in self.excluded)

    @property
    def trusted_mask(self) -> NDArray[np.bool_]:
        """(K, N) bool: sensor ``i`` is in ``sigma(k)`` at ``[k, i-1]``."""
        table = np.zeros((len(self.subsets), len(self.channel_names)), dtype=bool)
        for j, S in enumerate(self.subsets):
            table[j, [i - 1 for i in S]] = True
        return table[self.sigma_index]

    @property
    def excluded_sensors(self) -> NDArray[np.intp]:
        """(K, M) 1-based sensors left out by ``sigma(k)``."""
        return np.asarray(self.excluded, dtype=np.intp)[self.sigma_index]

    def decoded_correct_fraction(self) -> float:
        """See :func:`.sse_metrics.decoded_correct_fraction` (post-attack samples)."""
        return decoded_correct_fraction(self.t_s, self.trusted_mask, self.attacked_sensors,
                                        self.attack_start_s)

    def state_error_rms(self):
        """Post-attack :func:`.sse_metrics.state_error_rms` of ``x_hat`` against the true state."""
        return state_error_rms(self.t_s, self.x_true, self.x_hat, self.attack_start_s)

    def channel_traces(self, sensor: int) -> tuple[NDArray, NDArray, NDArray]:
        """``(C_i x, C_i x_hat, y_i)`` for 1-based ``sensor``, in the channel's SI unit."""
        row = self.C[sensor - 1]
        return self.x_true @ row, self.x_hat @ row, self.y[:, sensor - 1]


def _suite(suite: SensorSuite | str) -> SensorSuite:
    return sensor_suite(suite) if isinstance(suite, str) else suite


def simulate_secure_loop(suite: SensorSuite | str, attacks: Sequence[SensorAttack] |
                         SensorAttackSchedule = (), config: SecureLoopConfig = SecureLoopConfig(),
                         model: AttitudeModel | None = None,
                         estimator: SecureStateEstimator | None = None,
                         attack_start_s: float | None = None) -> SecureLoopResult:
    """Run the noise-free closed loop of the module docstring.

    Parameters
    ----------
    suite : SensorSuite or str
    attacks : sequence of SensorAttack or SensorAttackSchedule
    config : SecureLoopConfig
    model : AttitudeModel, optional
        Plant and estimator model (default nominal).
    estimator : SecureStateEstimator, optional
        Reused (after ``reset``) instead of building a new one; must match ``suite``.
    attack_start_s : float, optional
        Start of the metric window (default: the earliest attack onset, else
        ``config.attack_start_s``).

    Returns
    -------
    SecureLoopResult
    """
    suite = _suite(suite)
    model = AttitudeModel() if model is None else model
    schedule = attacks if isinstance(attacks, SensorAttackSchedule) else \
        SensorAttackSchedule(list(attacks), suite)
    schedule.reset()
    if estimator is None:
        estimator = SecureStateEstimator.from_suite(suite, config.attacks, model,
                                                    design=config.design)
    if estimator.C.shape != suite.C.shape or not np.allclose(estimator.C, suite.C):
        raise SweepError(f'the estimator was built for another sensor suite than {suite.name!r}')
    x0_hat = None if config.initial_estimate_deg is None else \
        np.radians(config.initial_estimate_deg)
    estimator.reset(x0_hat)
    K = pd_gains(model.inertia, config.natural_frequency_rad_s, config.damping_ratio)
    x0 = np.radians(np.concatenate([config.initial_rate_deg_s, config.initial_attitude_deg]))
    plant = LinearPlant(tuple(model.inertia), model.sample_time_s, x0)
    Ts = model.sample_time_s
    n_steps = int(np.ceil(config.duration_s / Ts - 1e-9))
    nS = len(estimator.subsets)
    N = suite.size
    XH, Aat = np.empty((n_steps, 6)), np.empty((n_steps, N))
    SIG, PI = np.empty(n_steps, dtype=np.intp), np.empty((n_steps, nS))
    AMB = np.empty(n_steps, dtype=bool)

    def attack(k, t, y):
        y, Aat[k] = schedule.apply(t, y)
        return y

    def secure_estimate(k, t, y, u_prev):
        est = estimator.step(y, u_prev)
        XH[k], SIG[k], PI[k], AMB[k] = est.x_hat, est.sigma_index, est.pi, est.ambiguous
        return est.x_hat

    loop = simulate_discrete_loop(plant, suite.C, K, n_steps, Ts,
                                  reference_by_tick={0: np.radians(config.reference_attitude_deg)},
                                  corrupt=attack, estimate=secure_estimate)
    start = attack_start_s if attack_start_s is not None else (
        schedule.first_start_s if np.isfinite(schedule.first_start_s) else config.attack_start_s)
    return SecureLoopResult(
        suite=suite.name, channel_names=tuple(suite.channel_names), units=tuple(suite.units),
        C=np.array(suite.C), t_s=loop.t_s, x_true=loop.x, x_hat=XH, y=loop.y, a=Aat, u=loop.u,
        sigma_index=SIG, pi=PI,
        ambiguous=AMB,
        subsets=estimator.subsets, excluded=estimator.excluded,
        attacked_sensors=schedule.attacked_sensors, attack_start_s=float(start))


@dataclass(frozen=True)
class SweepCase:
    """One line of the sweep: a constant bias on ``channel`` of ``suite`` for every magnitude.

    ``magnitudes`` are in deg for angle channels (unit rad) and deg/s for rate channels.
    """

    suite: str
    channel: str | int
    magnitudes: tuple[float, ...]


def default_sweep_cases(rate_magnitudes_deg_s: Sequence[float] = RATE_MAGNITUDES_DEG_S,
                        angle_magnitudes_deg: Sequence[float] = ANGLE_MAGNITUDES_DEG
                        ) -> tuple[SweepCase, ...]:
    """The report's sweep: six-sensor rate gyros 1-3, roll angle on six / nine / compact, and the
    nine-sensor summation sensor ``sum_phi_theta``."""
    rates, angles = tuple(rate_magnitudes_deg_s), tuple(angle_magnitudes_deg)
    return (SweepCase('six', 'gyro_p', rates), SweepCase('six', 'gyro_q', rates),
            SweepCase('six', 'gyro_r', rates), SweepCase('six', 'angle_phi', angles),
            SweepCase('nine', 'angle_phi', angles), SweepCase('nine', 'sum_phi_theta', angles),
            SweepCase('compact', 'lead_phi', angles))


@dataclass(frozen=True)
class SSEBiasSweepConfig:
    """Settings of :func:`sweep_sse_bias`.

    Attributes
    ----------
    loop : SecureLoopConfig
    cases : tuple of SweepCase or None
        ``None`` uses :func:`default_sweep_cases`.
    correct_fraction_threshold : float
        A run counts as *decoded correctly* when at least this share of post-attack samples
        trusts a subset without the attacked sensor (noise-free runs give exactly 0 or 1).
    """

    loop: SecureLoopConfig = field(default_factory=SecureLoopConfig)
    cases: tuple[SweepCase, ...] | None = None
    correct_fraction_threshold: float = 0.99

    def __post_init__(self):
        if not 0.0 < self.correct_fraction_threshold <= 1.0:
            raise SweepError('correct_fraction_threshold must lie in (0, 1], got '
                             f'{self.correct_fraction_threshold}')


@dataclass(frozen=True)
class SweepRow:
    """Result of one sweep run.

    ``magnitude`` is in ``unit`` (deg or deg/s); ``angle_error_rms_deg`` and
    ``rate_error_rms_deg_s`` are post-attack RMS of ``x_hat - x`` (true state) over the three
    angles / rates; ``channel_error_rms`` is the post-attack RMS of ``C_i (x_hat - x)`` on the
    attacked channel, in ``unit`` (about the bias itself when ``x_hat`` follows the attack).
    ``predicted_isolable`` is what the observability analysis says for that sensor.
    """

    suite: str
    sensor: int
    channel: str
    unit: str
    magnitude: float
    decoded_correct_fraction: float
    decoded_correctly: bool
    angle_error_rms_deg: float
    rate_error_rms_deg_s: float
    channel_error_rms: float
    predicted_isolable: bool


@dataclass(frozen=True)
class SSESweepResult:
    """All sweep rows plus the settings; printable as a table, dumpable as JSON."""

    rows: tuple[SweepRow, ...]
    config: SSEBiasSweepConfig

    def cases(self) -> list[dict]:
        """Per (suite, sensor): magnitudes, fractions and errors as arrays (figure input)."""
        out: dict[tuple[str, int], dict] = {}
        for r in self.rows:
            d = out.setdefault((r.suite, r.sensor), {
                'suite': r.suite, 'sensor': r.sensor, 'channel': r.channel, 'unit': r.unit,
                'predicted_isolable': r.predicted_isolable, 'magnitudes': [], 'fractions': [],
                'angle_error_rms_deg': [], 'rate_error_rms_deg_s': [], 'channel_error_rms': []})
            d['magnitudes'].append(r.magnitude)
            d['fractions'].append(r.decoded_correct_fraction)
            d['angle_error_rms_deg'].append(r.angle_error_rms_deg)
            d['rate_error_rms_deg_s'].append(r.rate_error_rms_deg_s)
            d['channel_error_rms'].append(r.channel_error_rms)
        arrays = ('magnitudes', 'fractions', 'angle_error_rms_deg', 'rate_error_rms_deg_s',
                  'channel_error_rms')
        return [{**d, **{k: np.asarray(d[k]) for k in arrays}} for d in out.values()]

    def summary_lines(self) -> list[str]:
        """One line per case: how many magnitudes decoded correctly, over which range."""
        lines = []
        for c in self.cases():
            ok = int(np.sum(c['fractions'] >= self.config.correct_fraction_threshold))
            total = len(c['magnitudes'])
            verdict = 'decoded correctly' if ok == total else (
                'decoded wrongly' if ok == 0 else 'mixed')
            lines.append(f"{c['suite']:<8} sensor {c['sensor']} ({c['channel']}): {ok}/{total} "
                         f"correct for {c['magnitudes'].min():g}-{c['magnitudes'].max():g} "
                         f"{c['unit']} -> {verdict}; analysis predicts "
                         f"{'isolable' if c['predicted_isolable'] else 'NOT isolable'}")
        return lines

    def table_text(self) -> str:
        """Fixed-width table of every run followed by the per-case summary."""
        head = (f"{'suite':<8} {'sensor':<18} {'bias':>12} {'decoded ok':>10} {'verdict':>8} "
                f"{'angle RMS':>12} {'rate RMS':>13} {'channel RMS':>15}")
        lines = [head, '-' * len(head)]
        for r in self.rows:
            lines.append(f"{r.suite:<8} {f'{r.sensor} {r.channel}':<18} "
                         f"{f'{r.magnitude:g} {r.unit}':>12} "
                         f"{100 * r.decoded_correct_fraction:>9.1f}% "
                         f"{'correct' if r.decoded_correctly else 'WRONG':>8} "
                         f"{r.angle_error_rms_deg:>8.4f} deg {r.rate_error_rms_deg_s:>7.4f} deg/s "
                         f"{f'{r.channel_error_rms:.4f} {r.unit}':>15}")
        return '\n'.join(lines + [''] + self.summary_lines())

    def to_dict(self) -> dict:
        return {'rows': [asdict(r) for r in self.rows],
                'summary': self.summary_lines(),
                'correct_fraction_threshold': self.config.correct_fraction_threshold,
                'loop': asdict(self.config.loop)}

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent)


def sweep_sse_bias(config: SSEBiasSweepConfig = SSEBiasSweepConfig(),
                   model: AttitudeModel | None = None,
                   progress: Callable[[int, int, SweepRow], None] | None = None) -> SSESweepResult:
    """Run every case of the deterministic bias sweep (see the module docstring).

    ``progress(done, total, row)``, if given, is called after every run (e.g. to show a progress
    indication; ``total`` is the number of runs of the whole sweep).

    Raises
    ------
    SweepError
        For an unknown suite or channel in a case.
    """
    model = AttitudeModel() if model is None else model
    loop = config.loop
    cases = default_sweep_cases() if config.cases is None else config.cases
    estimators: dict[str, SecureStateEstimator] = {}
    rows = []
    total = sum(len(case.magnitudes) for case in cases)
    for case in cases:
        try:
            suite = sensor_suite(case.suite)
            idx = suite.index(case.channel)
        except KeyError as exc:
            raise SweepError(exc.args[0]) from None
        if case.suite not in estimators:
            estimators[case.suite] = SecureStateEstimator.from_suite(
                suite, loop.attacks, model, design=loop.design)
        est = estimators[case.suite]
        unit = degree_unit(suite.units[idx])
        isolable = (idx + 1) in est.report.isolable_sensors
        for magnitude in case.magnitudes:
            attack = BiasAttack(channels=(idx + 1,), start_s=loop.attack_start_s,
                                magnitude=float(np.radians(magnitude)))
            res = simulate_secure_loop(suite, [attack], loop, model, est)
            frac = res.decoded_correct_fraction()
            err = res.state_error_rms()
            truth, estimate, _ = res.channel_traces(idx + 1)
            post = res.t_s >= loop.attack_start_s
            channel_rms = float(np.degrees(np.sqrt(np.mean((estimate - truth)[post] ** 2))))
            rows.append(SweepRow(
                suite=suite.name, sensor=idx + 1, channel=suite.channel_names[idx], unit=unit,
                magnitude=float(magnitude), decoded_correct_fraction=frac,
                decoded_correctly=frac >= config.correct_fraction_threshold,
                angle_error_rms_deg=err.angles_deg, rate_error_rms_deg_s=err.rates_deg_s,
                channel_error_rms=channel_rms,
                predicted_isolable=isolable))
            if progress is not None:
                progress(len(rows), total, rows[-1])
    return SSESweepResult(tuple(rows), config)
