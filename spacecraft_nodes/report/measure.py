"""The measurements behind `spacecraft report`: one function per entry of ``reference.yaml``.

Each function takes a :class:`Bench` (the protocol: quick or full, where figures go, a cache of
the runs several entries share) and returns a :class:`Measured` -- the value, how it is shown,
what it was measured on and the command that reproduces it.  The algebraic claims (``rho(A_cl)``,
ZOH = Tustin, full column rank, observability counts) are computed from the cores directly; the
closed-loop items run the layers' plain numpy loops, which the node graph reproduces sample for
sample (tests/*/test_graph.py); the graph itself is exercised by the report campaign
(:mod:`.graph_runs`).

The protocol of each run (horizon, attack time, seeds) is the shipped scenario's or the shipped
sweep's; ``quick`` shortens horizons and thins the swept values so the whole report runs in a
test, at the price of coarser numbers (the report says which protocol it used).
"""
from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np

__all__ = ['Measured', 'Bench', 'MEASUREMENTS', 'measure']


@dataclass(frozen=True)
class Measured:
    """One measured value.

    Attributes
    ----------
    value : Any
        What the reference value is checked against (number, bool, list), or None when the
        testbed cannot measure it (then ``detail`` says why).
    shown : str
        The value as printed in the report (with its unit).
    detail : str
        What it was measured on (protocol, seeds, spread).
    command : str
        The command that reproduces it.
    figure : Path or None
        A figure drawn for this entry.
    """

    value: Any
    shown: str
    detail: str = ''
    command: str = ''
    figure: Path | None = None


@dataclass
class Bench:
    """The protocol of one report: ``quick`` (short horizons, few seeds) or full, figure dir."""

    figure_dir: Path
    quick: bool = False
    seeds: tuple[int, ...] = ()
    cache: dict = field(default_factory=dict)

    def __post_init__(self):
        self.figure_dir = Path(self.figure_dir)
        if not self.seeds:
            self.seeds = (1, 2) if self.quick else tuple(range(1, 11))

    def once(self, key: str, make: Callable[[], Any]) -> Any:
        """``make()`` once per report (runs shared by several entries)."""
        if key not in self.cache:
            self.cache[key] = make()
        return self.cache[key]

    def figure(self, name: str) -> Path:
        self.figure_dir.mkdir(parents=True, exist_ok=True)
        return self.figure_dir / name


MEASUREMENTS: dict[str, Callable[[Bench], Measured]] = {}


def _measurement(fn: Callable[[Bench], Measured]) -> Callable[[Bench], Measured]:
    MEASUREMENTS[fn.__name__] = fn
    return fn


def measure(name: str, bench: Bench) -> Measured:
    """Run the measurement ``name`` (a key of :data:`MEASUREMENTS`)."""
    try:
        fn = MEASUREMENTS[name]
    except KeyError:
        raise KeyError(f'no measurement named {name!r}; known: {", ".join(sorted(MEASUREMENTS))}') \
            from None
    return fn(bench)


# ---------------------------------------------------------------------------------------------
# Model, controller, discretisation
# ---------------------------------------------------------------------------------------------

def _model():
    from spacecraft_nodes.core.control import closed_loop_matrix, pd_gains
    from spacecraft_nodes.core.model import AttitudeModel

    m = AttitudeModel()
    K = pd_gains(m.inertia)
    return m, K, closed_loop_matrix(m.A_d, m.B_d, K)


@_measurement
def spectral_radius(bench: Bench) -> Measured:
    """``rho(A_cl)``, ``A_cl = A_d - B_d K`` (report, "Discretisation")."""
    from spacecraft_nodes.core.model import spectral_radius as rho

    _, _, A_cl = _model()
    r = rho(A_cl)
    return Measured(r, f'{r:.5f}', 'A_cl = A_d - B_d K, nominal inertia, (w_n, zeta) = (0.1, 0.8), '
                    'Ts = 0.1 s')


@_measurement
def zoh_equals_tustin(bench: Bench) -> Measured:
    """ZOH (closed form and ``expm``) against the bilinear (Tustin) map of ``scipy.signal``."""
    from scipy.signal import cont2discrete

    from spacecraft_nodes.core.model import discretize_expm

    m, _, _ = _model()
    A_t, B_t, C_t, D_t, _ = cont2discrete((m.A_c, m.B_c, m.C, np.zeros((6, 3))), m.sample_time_s,
                                          method='bilinear')
    A_e, B_e = discretize_expm(m.A_c, m.B_c, m.sample_time_s)
    gap_tustin = max(np.abs(A_t - m.A_d).max(), np.abs(B_t - m.B_d).max())
    gap_expm = max(np.abs(A_e - m.A_d).max(), np.abs(B_e - m.B_d).max())
    nilpotent = float(np.abs(m.A_c @ m.A_c).max())
    holds = bool(nilpotent == 0.0 and gap_tustin < 1e-12 and gap_expm < 1e-12)
    return Measured(holds, 'holds' if holds else 'does not hold',
                    f'max|A_c^2| = {nilpotent:g}; max gap of (A_d, B_d) to Tustin '
                    f'{gap_tustin:.1e}, to expm {gap_expm:.1e} (the bilinear map\'s output '
                    f'matrices C_d, D_d describe its trapezoidal output and are not compared)',
                    'scipy.signal.cont2discrete(..., method="bilinear") vs core.model.discretize_zoh')


def _step_run():
    """Noise-free nominal loop: hold to 20 s, then a 10 deg step on every axis (inertia sweep's
    protocol at delta = 0)."""
    from spacecraft_nodes.core.step_metrics import step_metrics
    from spacecraft_nodes.fault_diagnosis.core.robustness import (STEP_DEG, STEP_TIME_S,
                                                                  SWEEP_DURATION_S,
                                                                  simulate_closed_loop)

    step = math.radians(STEP_DEG) * np.ones(3)
    run = simulate_closed_loop(SWEEP_DURATION_S, reference_rad=step, reference_time_s=STEP_TIME_S,
                               noise=False)
    metrics = [step_metrics(run.time_s, run.x[:, 3 + j], step[j], STEP_TIME_S, 0.02, y0=0.0)
               for j in range(3)]
    return run, metrics, STEP_DEG, STEP_TIME_S


_STEP_DETAIL = ('noise-free discrete loop (Ts = 0.1 s), 10 deg step on every axis at 20 s, '
                'per axis roll / pitch / yaw')
_STEP_COMMAND = 'spacecraft run step_response  (analyze: control.<axis>.overshoot_pct, settling_s)'


@_measurement
def overshoot_pct(bench: Bench) -> Measured:
    _, metrics, _, _ = bench.once('step', _step_run)
    v = [m.overshoot_pct for m in metrics]
    return Measured(float(np.max(v)), f'{np.max(v):.2f} %',
                    _STEP_DETAIL + ': ' + ' / '.join(f'{x:.3f}' for x in v) + ' %', _STEP_COMMAND)


@_measurement
def settling_s(bench: Bench) -> Measured:
    _, metrics, _, _ = bench.once('step', _step_run)
    v = [m.settling_s for m in metrics]
    return Measured(float(np.max(v)), f'{np.max(v):.1f} s',
                    _STEP_DETAIL + ' (+/-2 % band, resolved to one sample): '
                    + ' / '.join(f'{x:.1f}' for x in v) + ' s', _STEP_COMMAND)


@_measurement
def step_response_figure(bench: Bench) -> Measured:
    from spacecraft_nodes.report.figures import plot_step_responses

    run, metrics, step_deg, step_time_s = bench.once('step', _step_run)
    path = plot_step_responses(run.time_s, run.x[:, 3:], step_deg, step_time_s, metrics,
                               bench.figure('step_response.png'))
    return Measured(True, 'drawn', _STEP_DETAIL, _STEP_COMMAND + ' --plots DIR', path)


# ---------------------------------------------------------------------------------------------
# Fault diagnosis
# ---------------------------------------------------------------------------------------------

@_measurement
def fault_matrix_full_column_rank(bench: Bench) -> Measured:
    """``[B_f; D_f]`` has full column rank for every non-empty set of faulty channels."""
    from spacecraft_nodes.fault_diagnosis.core.uio import sensor_fault_matrices

    subsets = [c for q in range(1, 7) for c in itertools.combinations(range(6), q)]
    full = [np.linalg.matrix_rank(np.vstack(sensor_fault_matrices(6, 6, c))) == len(c)
            for c in subsets]
    return Measured(bool(all(full)), f'{sum(full)} / {len(subsets)} fault sets full rank',
                    'rank [B_f; D_f] = q for each of the 63 non-empty sets of faulty channels',
                    'fault_diagnosis.core.uio.sensor_fault_matrices + numpy.linalg.matrix_rank')


@_measurement
def uio_collapses(bench: Bench) -> Measured:
    """The delayed-UIO design on ``(A_cl, I)`` with sensor faults: ``L = 0``, ``F = 0``, ``E = A_cl``."""
    from spacecraft_nodes.fault_diagnosis.core.uio import design_uio, sensor_fault_matrices

    _, _, A_cl = _model()
    found = []
    for channels in ([1], [2, 4], list(range(6))):
        d = design_uio(A_cl, np.eye(6), *sensor_fault_matrices(6, 6, channels))
        found.append((d.L, d.is_collapsed, bool(np.allclose(d.E, A_cl))))
    ok = all(L == 0 and c and e for L, c, e in found)
    return Measured(ok, 'L = 0, F = 0, E = A_cl' if ok else f'not collapsed: {found}',
                    'design_uio(A_cl, I6, B_f = 0, D_f) for faults on {q}, {r, theta}, all six '
                    'channels (0-based 1; 2, 4; 0..5)',
                    'fault_diagnosis.core.uio.design_uio')


_UIO_SCENARIOS = ('uio_pitch_gyro_bias', 'uio_angle_sensor_bias', 'uio_two_faults')


def _uio_runs(bench: Bench) -> dict:
    """Per shipped UIO scenario and seed: the scores of its numpy loop (120 s, fault at 40 s).

    The loop is the one the graph reproduces sample for sample: the scenario's faults and its
    known initial state for the UIO (``uio.known_initial_state``, without which an angle fault's
    dead-reckoned reconstruction drifts off the noise floor).
    """
    from spacecraft_nodes.core.sensors import sensor_suite
    from spacecraft_nodes.fault_diagnosis.core.faults import FaultSchedule
    from spacecraft_nodes.fault_diagnosis.core.metrics import score_faults
    from spacecraft_nodes.fault_diagnosis.core.robustness import simulate_closed_loop
    from spacecraft_nodes.fault_diagnosis.core.uio import channel_noise_sigma
    from spacecraft_nodes.fault_diagnosis.scenario import uio_initial_state
    from spacecraft_nodes.scenario import load_scenario

    suite = sensor_suite('six')
    sigma = channel_noise_sigma(suite)
    out, duration = {}, None
    for name in _UIO_SCENARIOS:
        s = load_scenario(name, ['duration_s=80'] if bench.quick else [])
        duration = float(s.duration_s)
        x0, x0_sigma = uio_initial_state(s) if s.uio.known_initial_state else (None, None)
        schedule = FaultSchedule(tuple(f.to_fault(suite) for f in s.faults), suite.size)
        rows = []
        for seed in bench.seeds:
            run = simulate_closed_loop(duration, schedule=schedule, seed=seed, uio_x0=x0,
                                       uio_x0_sigma=x0_sigma)
            score = score_faults(run.time_s, run.a_true, run.a_hat, run.events, noise_sigma=sigma)
            rows.append((seed, run, score))
        out[name] = rows
    return {'duration_s': duration, 'sigma': sigma, 'runs': out}


def _uio_detail(bench, data) -> str:
    return (f"numpy loop of the shipped scenario (noise 0.05 deg/s, 0.01 deg, the UIO from the "
            f"known initial state), "
            f"{data['duration_s']:g} s, fault at 40 s, seeds {bench.seeds[0]}..{bench.seeds[-1]}")


_UIO_COMMAND = 'spacecraft run uio_pitch_gyro_bias --seed N; spacecraft analyze BAG --json (fault_diagnosis.channels)'


@_measurement
def uio_lock_samples(bench: Bench) -> Measured:
    data = bench.once('uio', lambda: _uio_runs(bench))
    lags = [s['gyro_q'].reconstruction_delay_samples for _, _, s in data['runs']['uio_pitch_gyro_bias']]
    worst = None if any(v is None for v in lags) else max(lags)
    return Measured(worst, 'never locked' if worst is None else f'{worst} samples (worst seed)',
                    _uio_detail(bench, data) + f'; per seed: {lags}', _UIO_COMMAND)


@_measurement
def uio_rmse_deg_s(bench: Bench) -> Measured:
    data = bench.once('uio', lambda: _uio_runs(bench))
    rmse = np.array([s['gyro_q'].reconstruction_rmse for _, _, s in       # deg/s already
                     data['runs']['uio_pitch_gyro_bias']])
    return Measured(float(rmse.mean()), f'{rmse.mean():.4f} deg/s (mean)',
                    _uio_detail(bench, data) + f'; range {rmse.min():.4f}..{rmse.max():.4f} deg/s '
                    f'over {len(rmse)} seeds, noise sigma 0.05 deg/s', _UIO_COMMAND)


@_measurement
def uio_all_scenarios(bench: Bench) -> Measured:
    data = bench.once('uio', lambda: _uio_runs(bench))
    # the scores are in the channel's degree unit (deg/s, deg); the noise sigma is SI
    sigma = dict(zip(('gyro_p', 'gyro_q', 'gyro_r', 'angle_phi', 'angle_theta', 'angle_psi'),
                     np.degrees(data['sigma'])))
    parts, ok = [], True
    for name, rows in data['runs'].items():
        for ch in rows[0][2].channels:
            lags = [s[ch.channel_name].reconstruction_delay_samples for _, _, s in rows]
            ratio = [s[ch.channel_name].reconstruction_rmse / sigma[ch.channel_name]
                     for _, _, s in rows]
            isolated = all(s[ch.channel_name].isolated for _, _, s in rows)
            ok &= all(v is not None and v <= 2 for v in lags) and isolated \
                and all(0.9 <= r <= 1.1 for r in ratio)
            worst = int(np.argmax(ratio))
            parts.append(f'{name} {ch.channel_name}: lock <= '
                         f'{max((v for v in lags if v is not None), default="never")} samples, '
                         f'RMSE {min(ratio):.2f}..{max(ratio):.2f} sigma (worst: seed '
                         f'{rows[worst][0]}), isolated {isolated}')
        false = sum(s.false_alarms for _, _, s in rows)
        parts.append(f'{name}: {false} false alarm(s)')
        ok &= false == 0
    return Measured(ok, 'holds' if ok else 'does not hold',
                    _uio_detail(bench, data) + '; ' + '; '.join(parts) +
                    ' (claim: lock within 2 samples, RMSE within 0.9..1.1 sigma, isolated, no '
                    'false alarm)', _UIO_COMMAND)


@_measurement
def fault_reconstruction_figure(bench: Bench) -> Measured:
    from spacecraft_nodes.fault_diagnosis.plots import plot_fault_reconstruction

    data = bench.once('uio', lambda: _uio_runs(bench))
    seed, run, _ = data['runs']['uio_pitch_gyro_bias'][0]
    path = plot_fault_reconstruction(run.time_s, run.y[:, 1], run.x_hat[:, 1], run.a_hat[:, 1],
                                     run.a_true[:, 1], bench.figure('fault_reconstruction_gyro_q.png'),
                                     channel_label='pitch rate', unit='deg/s', truth=run.x[:, 1],
                                     title=f'Scenario 1: +0.3 deg/s pitch-gyro bias at 40 s '
                                           f'(seed {seed})')
    return Measured(True, 'drawn', _uio_detail(bench, data), _UIO_COMMAND.replace(
        '--json (fault_diagnosis.channels)', '--plots DIR'), path)


def _inertia(bench: Bench):
    from spacecraft_nodes.fault_diagnosis.core.robustness import InertiaSweepConfig, inertia_sweep

    deltas = (-0.6, -0.3, 0.0, 0.3, 0.6) if bench.quick else None
    config = InertiaSweepConfig() if deltas is None else InertiaSweepConfig(deltas=deltas)
    return inertia_sweep(config)


def _inertia_detail(result) -> str:
    d = [100 * c.delta for c in result.cases]
    return (f'deltas {min(d):+.0f} .. {max(d):+.0f} % ({len(d)} values), 10 deg step at 20 s, '
            f'{result.config.duration_s:g} s, noisy run for the residual, noise-free for the step')


_INERTIA_COMMAND = 'spacecraft sweep inertia --out DIR'


@_measurement
def inertia_worst_residual_over_mu(bench: Bench) -> Measured:
    r = bench.once('inertia', lambda: _inertia(bench))
    return Measured(r.worst_ratio, f'{r.worst_ratio:.3f} mu',
                    _inertia_detail(r) + f'; noise-free model error {r.worst_ratio_noise_free:.3f} '
                    f'mu; false alarms {sum(c.false_alarms for c in r.cases)}', _INERTIA_COMMAND)


@_measurement
def inertia_overshoot_at_plus_60(bench: Bench) -> Measured:
    r = bench.once('inertia', lambda: _inertia(bench))
    case = max(r.cases, key=lambda c: c.delta)
    low = min(r.cases, key=lambda c: c.delta)
    v = float(np.max(case.overshoot_pct))
    return Measured(v, f'{v:.2f} %', _inertia_detail(r) + f'; at delta = {100 * case.delta:+.0f} %'
                    f' (worst axis); {np.max(low.overshoot_pct):.2f} % at '
                    f'{100 * low.delta:+.0f} %', _INERTIA_COMMAND)


@_measurement
def inertia_all_stable(bench: Bench) -> Measured:
    r = bench.once('inertia', lambda: _inertia(bench))
    rho = [c.spectral_radius for c in r.cases]
    settle = [float(np.max(c.settling_time_s)) for c in r.cases]
    ok = r.all_stable and r.all_settled
    return Measured(ok, 'holds' if ok else 'does not hold',
                    _inertia_detail(r) + f'; spectral radius {min(rho):.4f}..{max(rho):.4f}, '
                    f'settling {min(settle):.1f}..{max(settle):.1f} s', _INERTIA_COMMAND)


@_measurement
def inertia_sweep_figure(bench: Bench) -> Measured:
    from spacecraft_nodes.fault_diagnosis.plots import plot_inertia_sweep

    r = bench.once('inertia', lambda: _inertia(bench))
    path = plot_inertia_sweep(r, bench.figure('inertia_sweep.png'))
    return Measured(True, 'drawn', _inertia_detail(r), _INERTIA_COMMAND, path)


# ---------------------------------------------------------------------------------------------
# Secure state estimation
# ---------------------------------------------------------------------------------------------

def _observability(suite_name: str, attacks: int = 1):
    from spacecraft_nodes.core.sensors import sensor_suite
    from spacecraft_nodes.secure_estimation.core.observability import analyze_suite_observability

    return analyze_suite_observability(sensor_suite(suite_name), attacks)


def _level2_observable(report) -> list[list[int]]:
    return [[int(i) for i in s] for s in report.observable_level2]


@_measurement
def observable_subsets_six(bench: Bench) -> Measured:
    rep = _observability('six', 1)
    subsets = sorted(_level2_observable(rep))
    total = math.comb(6, rep.level2_size)
    return Measured(subsets, ', '.join('{' + ','.join(map(str, s)) + '}' for s in subsets),
                    f'{len(subsets)} of {total} {rep.level2_size}-sensor subsets of (A_d, C_J) '
                    'observable (1-based sensors: 1-3 gyros, 4-6 angles)',
                    'spacecraft observability --sensors 6')


@_measurement
def observable_pairs_six(bench: Bench) -> Measured:
    from spacecraft_nodes.core.sensors import sensor_suite
    from spacecraft_nodes.secure_estimation.core.observability import is_observable

    m, _, _ = _model()
    C = sensor_suite('six').C
    pairs = list(itertools.combinations(range(6), 2))
    n = sum(is_observable(m.A_d, C[list(p)]) for p in pairs)
    return Measured(int(n), f'{n} of {len(pairs)}', 'rank test of (A_d, C_J) for every J with '
                    '|J| = N - 2M = 2', 'spacecraft observability --sensors 6 --attacks 2')


def _sse_sweep(bench: Bench):
    from spacecraft_nodes.secure_estimation.core.sweep import (ANGLE_MAGNITUDES_DEG,
                                                               RATE_MAGNITUDES_DEG_S,
                                                               SecureLoopConfig,
                                                               SSEBiasSweepConfig,
                                                               default_sweep_cases, sweep_sse_bias)

    if bench.quick:
        rates, angles = (RATE_MAGNITUDES_DEG_S[0], RATE_MAGNITUDES_DEG_S[-1]), \
            (ANGLE_MAGNITUDES_DEG[0], ANGLE_MAGNITUDES_DEG[-1])
        loop = SecureLoopConfig(duration_s=60.0)
    else:
        rates, angles, loop = RATE_MAGNITUDES_DEG_S, ANGLE_MAGNITUDES_DEG, SecureLoopConfig()
    return sweep_sse_bias(SSEBiasSweepConfig(loop=loop, cases=default_sweep_cases(rates, angles)))


def _sse_cases(bench: Bench) -> tuple[list[dict], Any]:
    result = bench.once('sse_sweep', lambda: _sse_sweep(bench))
    return result.cases(), result.config


def _sse_detail(cases, config, pick) -> str:
    parts = []
    for c in cases:
        if pick(c):
            fr = c['fractions']
            parts.append(f"{c['suite']} sensor {c['sensor']} ({c['channel']}): "
                         f"{c['magnitudes'].min():g}..{c['magnitudes'].max():g} {c['unit']}, "
                         f"{100 * fr.min():.1f}..{100 * fr.max():.1f} % of the post-attack samples "
                         "decoded correctly")
    return (f"noise-free deterministic sweep, {config.loop.duration_s:g} s, bias from "
            f"{config.loop.attack_start_s:g} s; " + '; '.join(parts))


_SSE_COMMAND = 'spacecraft sweep sse-bias --out DIR'


@_measurement
def rate_attacks_decoded(bench: Bench) -> Measured:
    cases, config = _sse_cases(bench)
    pick = (lambda c: c['suite'] == 'six' and c['unit'] == 'deg/s')
    ok = all(np.all(c['fractions'] >= config.correct_fraction_threshold)
             for c in cases if pick(c))
    return Measured(bool(ok), 'holds' if ok else 'does not hold', _sse_detail(cases, config, pick),
                    _SSE_COMMAND)


@_measurement
def roll_angle_attack_fooled(bench: Bench) -> Measured:
    cases, config = _sse_cases(bench)
    pick = (lambda c: c['suite'] == 'six' and c['channel'] == 'angle_phi')
    ok = all(np.all(c['fractions'] < config.correct_fraction_threshold)
             for c in cases if pick(c))
    return Measured(bool(ok), 'holds' if ok else 'does not hold', _sse_detail(cases, config, pick),
                    _SSE_COMMAND)


@_measurement
def nine_sensor_roll_rejected(bench: Bench) -> Measured:
    cases, config = _sse_cases(bench)
    pick = (lambda c: c['suite'] in ('nine', 'compact'))
    ok = all(np.all(c['fractions'] >= config.correct_fraction_threshold)
             for c in cases if pick(c))
    return Measured(bool(ok), 'holds' if ok else 'does not hold', _sse_detail(cases, config, pick),
                    _SSE_COMMAND + '; spacecraft run sse9_roll_angle_attack')


@_measurement
def nine_sensor_observable_subsets(bench: Bench) -> Measured:
    rep = _observability('nine', 1)
    n, total = len(rep.observable_level2), math.comb(9, rep.level2_size)
    return Measured(n, f'{n} of {total}', f'{rep.level2_size}-sensor subsets of the nine-sensor '
                    f'suite (y7 = phi + theta, y8 = theta + psi, y9 = phi + psi); Theorem 1 '
                    f'{"holds" if rep.theorem1_holds else "fails"}',
                    'spacecraft observability --sensors 9')


@_measurement
def compact_observable_subsets(bench: Bench) -> Measured:
    rep = _observability('compact', 1)
    n, total = len(rep.observable_level2), math.comb(6, rep.level2_size)
    return Measured(n, f'{n} of {total}', 'the compact suite: lead_i = angle_i + tau rate_i, '
                    'lag_jk = (angle_j + angle_k) - tau (rate_j + rate_k), tau = 0.5 s',
                    'spacecraft observability --sensors compact')


def _sse_case_figure(bench: Bench, suite: str, name: str, title: str) -> Measured:
    from spacecraft_nodes.secure_estimation.core.sensor_attacks import bias_deg
    from spacecraft_nodes.secure_estimation.core.sweep import SecureLoopConfig, simulate_secure_loop
    from spacecraft_nodes.secure_estimation.plots import plot_secure_loop_result

    config = SecureLoopConfig(duration_s=80.0 if bench.quick else 120.0)
    result = simulate_secure_loop(suite, [bias_deg([4], magnitude_deg=5.0,
                                                   start_s=config.attack_start_s)], config)
    path = plot_secure_loop_result(result, bench.figure(name), title=title)
    frac = result.decoded_correct_fraction()
    return Measured(True, f'drawn; {100 * frac:.1f} % decoded correctly',
                    f'noise-free loop, +5 deg bias on sensor 4 (roll angle) from '
                    f'{config.attack_start_s:g} s, {config.duration_s:g} s',
                    f'spacecraft run {"sse" if suite == "six" else "sse9"}_roll_angle_attack; '
                    'spacecraft analyze BAG --plots DIR', path)


@_measurement
def sse_failure_figure(bench: Bench) -> Measured:
    return _sse_case_figure(bench, 'six', 'sse_roll_angle_attack.png',
                            'six sensors: +5 deg on the roll-angle sensor (4) at 40 s')


@_measurement
def sse_success_figure(bench: Bench) -> Measured:
    return _sse_case_figure(bench, 'nine', 'sse9_roll_angle_attack.png',
                            'nine sensors: +5 deg on the roll-angle sensor (4) at 40 s')


# ---------------------------------------------------------------------------------------------
# Chua synchronisation and the lc threshold
# ---------------------------------------------------------------------------------------------

SYNC_LEVEL = 1e-2
"""The report's synchronisation mark: ``|xi - xi_hat|`` below 1e-2."""


def below_from_s(t: np.ndarray, error: np.ndarray, level: float = SYNC_LEVEL) -> float:
    """First time after which ``error`` stays below ``level`` (NaN if it ends above it)."""
    t = np.asarray(t, dtype=float)
    above = np.flatnonzero(~(np.asarray(error, dtype=float) < level))
    if above.size == 0:
        return float(t[0])
    if above[-1] == len(t) - 1:
        return float('nan')
    return float(t[above[-1] + 1])


def _sync():
    from spacecraft_nodes.encoding.core.chua import simulate_sync

    return simulate_sync(2.0)


_SYNC_COMMAND = 'spacecraft run chua_sync --in-process; spacecraft analyze BAG --json (encoding.sync_*)'


@_measurement
def sync_below_1e_2_from_s(bench: Bench) -> Measured:
    s = bench.once('sync', _sync)
    t_sync = below_from_s(s.t, s.error)
    at = float(np.interp(0.3, s.t, s.error))
    return Measured(t_sync, f'{t_sync:.3f} s',
                    f'simulate_sync over 2 s, 1 kHz link, lc = 8, slave from 0; |xi - xi_hat| at '
                    f'0.3 s = {at:.1e} (chaotic: its last digits are this CPU\'s)', _SYNC_COMMAND)


@_measurement
def sync_figure(bench: Bench) -> Measured:
    from spacecraft_nodes.encoding.plots import plot_sync

    s = bench.once('sync', _sync)
    path = bench.figure('encoding_sync.png')
    plot_sync(s.t, s.xi, s.xi_hat, path=path)
    return Measured(True, 'drawn', '2 s, lc = 8', _SYNC_COMMAND.replace(
        '--json (encoding.sync_*)', '--plots DIR'), path)


LC_VALUES = (0.0, 0.5, 1.0, 1.5, 2.0, 2.23, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0)
"""The swept coupling gains (circuit units), around the worst-case threshold alpha/7."""


def lc_sweep(lc_values=LC_VALUES, duration_s: float = 4.0) -> dict:
    """Synchronisation against the coupling gain ``lc``, Pecora-Carroll and x-only coupling.

    One master drives a batch of slaves (one per ``lc``, from the same initial state); per
    ``lc``: the time after which ``|xi - xi_hat|`` stays below :data:`SYNC_LEVEL` (NaN if it
    ends above), the final error, and the conditional Lyapunov exponent of the x-error
    (:func:`~spacecraft_nodes.encoding.core.chua.conditional_lyapunov_exponent`).
    """
    from spacecraft_nodes.encoding.core.chua import (coupling_threshold,
                                                     conditional_lyapunov_exponent, simulate_sync)

    lc = np.asarray(lc_values, dtype=float)
    out = {'lc': lc, 'duration_s': duration_s, 'threshold': coupling_threshold(),
           'lyapunov': conditional_lyapunov_exponent(lc)}
    for coupling in ('pecora_carroll', 'x_only'):
        s = simulate_sync(duration_s, lc=lc, coupling=coupling)
        err = s.error
        out[coupling] = {
            't': s.t, 'error': err,
            'sync_from_s': np.array([below_from_s(s.t, err[:, i]) for i in range(len(lc))]),
            'final_error': err[-1].copy()}
    return out


def _lc(bench: Bench) -> dict:
    return lc_sweep(LC_VALUES[::2] + (8.0,) if bench.quick else LC_VALUES,
                    2.0 if bench.quick else 4.0)


_LC_COMMAND = 'spacecraft report  # measure.lc_sweep (the only sweep of lc)'


@_measurement
def lc_threshold(bench: Bench) -> Measured:
    d = bench.once('lc', lambda: _lc(bench))
    # lambda(lc) = -lc - alpha <1 + g'>: its zero is lambda(lc) + lc for any swept lc
    zero = float(d['lyapunov'][0] + d['lc'][0])
    pc, xo = d['pecora_carroll']['sync_from_s'], d['x_only']['sync_from_s']
    first_xo = next((float(v) for v, s in zip(d['lc'], xo) if np.isfinite(s)), float('nan'))
    return Measured(d['threshold'], f"{d['threshold']:.3f} (alpha/7)",
                    f"worst-case bound alpha max(-(1+m0), -(1+m1)); sweep of lc "
                    f"{d['lc'].min():g}..{d['lc'].max():g} over {d['duration_s']:g} s: "
                    f"Pecora-Carroll below 1e-2 for "
                    f"{int(np.isfinite(pc).sum())}/{len(pc)} lc values; "
                    + (f"x-only coupling first synchronises at lc = {first_xo:g}"
                       if math.isfinite(first_xo) else
                       "x-only coupling (no Pecora-Carroll drive) synchronises for none")
                    + f"; the attractor-averaged conditional Lyapunov exponent of the x-error "
                    f"-lc - alpha <1 + g'> is negative for lc > {zero:.2f}", _LC_COMMAND)


@_measurement
def lc_sweep_figure(bench: Bench) -> Measured:
    from spacecraft_nodes.report.figures import plot_lc_sweep

    d = bench.once('lc', lambda: _lc(bench))
    path = plot_lc_sweep(d, bench.figure('lc_sweep.png'))
    return Measured(True, 'drawn', f"lc {d['lc'].min():g}..{d['lc'].max():g}, "
                    f"{d['duration_s']:g} s per slave", _LC_COMMAND, path)


# ---------------------------------------------------------------------------------------------
# Nonlinear encoding
# ---------------------------------------------------------------------------------------------

ENCODING_DURATION_S = 10.0
ENCODING_ATTACK_S = 5.0
"""The shipped encoding scenarios' protocol: 10 s, x(0) = (5, -3, 2) deg, attack 1 N m at 5 s."""


def _encoding(bench: Bench):
    """Four runs of the continuous loop: encoded / classical, without / with the attack."""
    from spacecraft_nodes.encoding.core.continuous_loop import ContinuousLoopConfig, simulate_batch
    from spacecraft_nodes.encoding.core.stealthy_attack import StealthyAttackParameters

    duration, start = (6.0, 3.5) if bench.quick else (ENCODING_DURATION_S, ENCODING_ATTACK_S)
    base = ContinuousLoopConfig(duration_s=duration)
    attack = StealthyAttackParameters(start_time_s=start)
    members = [base, replace(base, encoding_enabled=False), replace(base, attack=attack),
               replace(base, encoding_enabled=False, attack=attack)]
    result = simulate_batch(members)
    return {'on': result.member(0), 'off': result.member(1), 'attack_on': result.member(2),
            'attack_off': result.member(3), 'duration_s': duration, 'attack_s': start}


def _encoding_detail(d) -> str:
    return (f"continuous loop, 1 kHz link, {d['duration_s']:g} s, x(0) = (5, -3, 2) deg, "
            f"noise off, Lemma-1 attack 1 N m on pitch at {d['attack_s']:g} s")


@_measurement
def zero_cost_relative_difference(bench: Bench) -> Measured:
    from spacecraft_nodes.encoding.core.metrics import relative_trajectory_difference

    d = bench.once('encoding', lambda: _encoding(bench))
    diff = relative_trajectory_difference(d['on'].x, d['off'].x)
    return Measured(diff, f'{diff:.1e}', _encoding_detail(d).split(', noise off')[0] +
                    ', no attack: encoded against classical true state; encoded residual max '
                    f"{d['on'].residual.max():.1e} against mu = {float(d['on'].mu):.1e}",
                    'spacecraft compare BAG_OFF BAG_ON --json (trajectory.relative_difference), '
                    'bags of encoding_no_attack with encoding.enabled false / true')


@_measurement
def classical_residual_below_mu(bench: Bench) -> Measured:
    d = bench.once('encoding', lambda: _encoding(bench))
    run = d['attack_off']
    post = run.t >= d['attack_s']
    peak, mu = float(run.residual[post].max()), float(run.mu)
    alarmed = bool(np.isfinite(run.alarm_time_s))
    ok = peak < mu and not alarmed
    return Measured(ok, f'peak {peak:.1e} < mu {mu:.1e}' if ok else f'peak {peak:.1e}, mu {mu:.1e}',
                    _encoding_detail(d) + ', encoding off; '
                    f'{math.log10(mu / max(peak, 1e-300)):.1f} decades below mu, alarm '
                    f'{"raised" if alarmed else "never raised"}',
                    'spacecraft run stealthy_attack_unencoded; spacecraft analyze BAG --json')


@_measurement
def residual_jump_decades(bench: Bench) -> Measured:
    from spacecraft_nodes.encoding.core.metrics import residual_jump_decades as jump

    d = bench.once('encoding', lambda: _encoding(bench))
    run = d['attack_on']
    j = jump(run.t, run.residual, d['attack_s'], y=run.y)
    peak, mu = float(run.residual[run.t >= d['attack_s']].max()), float(run.mu)
    delay = float(run.alarm_time_s) - d['attack_s']
    return Measured(j, f'{j:.1f} decades', _encoding_detail(d) + f', encoding on; peak {peak:.1e}'
                    f', {math.log10(peak / mu):.1f} decades above mu = {mu:.1e}; alarm after '
                    f'{delay * 1e3:.0f} ms', 'spacecraft run stealthy_attack_encoded; '
                    'spacecraft analyze BAG --json (encoding.residual_jump_decades)')


@_measurement
def encoding_comparison_figure(bench: Bench) -> Measured:
    from spacecraft_nodes.encoding.plots import plot_encoding_comparison

    d = bench.once('encoding', lambda: _encoding(bench))
    on, off = d['attack_on'], d['attack_off']
    path = bench.figure('encoding_comparison.png')
    plot_encoding_comparison(on.t, off.residual, on.residual, float(on.mu), off.x[:, 4],
                             on.x[:, 4], off.x_hat[:, 4], on.x_hat[:, 4],
                             t_attack_s=d['attack_s'], axis_name='pitch', path=path)
    return Measured(True, 'drawn', _encoding_detail(d),
                    'spacecraft compare BAG_ATT_OFF BAG_ATT_ON --plots DIR', path)


ATTACKER_HORIZON_S = 80.0
"""How long the attacker's own copy is followed to see ``u_a -> 0``."""


def attacker_copy(horizon_s: float = ATTACKER_HORIZON_S, link_period_s: float = 1e-3):
    """The Lemma-1 attacker alone (its copy does not depend on the plant): ``t, u_a``.

    ``x_a' = A x_a + B u_a``, ``u_a = -K x_a + r_a`` from ``x_a(0) = 0`` at the attack start,
    stepped at the link period as the network node does.
    """
    from spacecraft_nodes.core.control import pd_gains
    from spacecraft_nodes.core.sensors import sensor_suite
    from spacecraft_nodes.encoding.core.stealthy_attack import (StealthyAttacker,
                                                                StealthyAttackParameters)

    m, _, _ = _model()
    attacker = StealthyAttacker(StealthyAttackParameters(start_time_s=0.0), m.A_c, m.B_c,
                                sensor_suite('six').C, pd_gains(m.inertia))
    n = int(round(horizon_s / link_period_s))
    t = np.arange(n) * link_period_s
    u_a = np.empty((n, 3))
    for k in range(n):
        u_a[k] = attacker.inject(t[k])[0]
        attacker.advance(t[k], link_period_s)
    return t, u_a


@_measurement
def attacker_u_a_decays(bench: Bench) -> Measured:
    d = bench.once('encoding', lambda: _encoding(bench))
    t, u_a = bench.once('attacker', attacker_copy)
    mag = np.abs(u_a[:, 1])
    peak, last = float(mag.max()), float(mag[-1])
    below = np.flatnonzero(mag >= 0.01 * peak)
    settle = float(t[below[-1] + 1]) if below[-1] + 1 < len(t) else float('nan')
    run = d['attack_on']
    post = run.t >= d['attack_s']
    r_peak, r_last = float(run.residual[post].max()), float(run.residual[-1])
    ok = last < 0.01 * peak and r_last < r_peak
    return Measured(ok, f'|u_a| {peak:.2f} -> {last:.1e} N m in {t[-1]:.0f} s',
                    f'the attacker\'s copy from its start (1 N m on pitch): |u_a| below 1 % of '
                    f'its peak from {settle:.1f} s after the start; in the encoded loop '
                    f'({_encoding_detail(d)}) the residual is {r_peak:.1e} at its peak and '
                    f'{r_last:.1e} at the end, the alarm staying latched',
                    'spacecraft run stealthy_attack_encoded; /network/stealthy_attack (u_a)')


@_measurement
def attack_setpoint_deg(bench: Bench) -> Measured:
    from spacecraft_nodes.core.control import pd_gains
    from spacecraft_nodes.encoding.core.stealthy_attack import StealthyAttackParameters

    m, _, _ = _model()
    K_p = pd_gains(m.inertia)[1, 4]
    r_a = StealthyAttackParameters().r_a_n_m
    v = math.degrees(r_a / K_p)
    return Measured(v, f'{v:.0f} deg', f'r_a = {r_a:g} N m (the shipped attack) over K_p = '
                    f'omega_n^2 I_y = {K_p:.3f} N m/rad', 'scenario stealthy_attack.r_a_n_m')


def _eps(bench: Bench):
    from spacecraft_nodes.encoding.core.sweep import DEFAULT_EPS_VALUES, sweep_epsilon

    values = (1e-9, 1e-8, 1e-6, 0.01, 0.15, 0.3) if bench.quick else DEFAULT_EPS_VALUES
    return sweep_epsilon(values, post_attack_s=1.0 if bench.quick else 2.0)


@_measurement
def eps_detection_delay_at_default_s(bench: Bench) -> Measured:
    from spacecraft_nodes.encoding.core.encoding import DEFAULT_EPS

    s = bench.once('eps', lambda: _eps(bench))
    i = int(np.argmin(np.abs(s.eps - DEFAULT_EPS)))
    delay = float(s.detection_delay_s[i])
    parts = ', '.join(f'{e:g}: ' + ('never' if not np.isfinite(v) else f'{v * 1e3:.0f} ms')
                      for e, v in zip(s.eps, s.detection_delay_s))
    return Measured(delay, f'{delay * 1e3:.0f} ms at eps = {DEFAULT_EPS:g}',
                    f'Lemma-1 attack at {s.attack_start_s:g} s; delay per eps: {parts}; fast '
                    f'(<= {s.fast_detection_s:g} s) for every eps >= {s.fast_region_eps_min:g}',
                    'spacecraft sweep epsilon --out DIR')


@_measurement
def eps_default_within_guard(bench: Bench) -> Measured:
    from spacecraft_nodes.encoding.core.encoding import DEFAULT_EPS

    s = bench.once('eps', lambda: _eps(bench))
    i = int(np.argmin(np.abs(s.eps - DEFAULT_EPS)))
    clips = int(s.encoder_guard_count[i] + s.decoder_guard_count[i])
    beyond = [(e, int(a + b)) for e, a, b in zip(s.eps, s.encoder_guard_count,
                                                  s.decoder_guard_count) if e > s.eps_guard_free]
    ok = bool(s.within_guard[i]) and clips == 0
    return Measured(ok, f'{clips} clips at eps = {DEFAULT_EPS:g}',
                    f'guard-free up to eps = {s.eps_guard_free:.3f} (0.5 / |xi|max); beyond it: '
                    + (', '.join(f'{c} clips at {e:g}' for e, c in beyond) or 'none swept'),
                    'spacecraft sweep epsilon --out DIR')


@_measurement
def epsilon_sweep_figure(bench: Bench) -> Measured:
    from spacecraft_nodes.encoding.plots import plot_epsilon_sweep

    s = bench.once('eps', lambda: _eps(bench))
    path = bench.figure('epsilon_sweep.png')
    plot_epsilon_sweep(s, path=path)
    return Measured(True, 'drawn', f'{len(s.eps)} values of eps', 'spacecraft sweep epsilon', path)


def _iss(bench: Bench):
    from spacecraft_nodes.encoding.core.sweep import DEFAULT_R_A_VALUES_N_M, sweep_attack_magnitude

    values = (0.5, 1.0, 2.0) if bench.quick else DEFAULT_R_A_VALUES_N_M
    return sweep_attack_magnitude(values, post_attack_s=3.0 if bench.quick else 20.0)


@_measurement
def iss_r_squared(bench: Bench) -> Measured:
    s = bench.once('iss', lambda: _iss(bench))
    return Measured(s.r_squared, f'R^2 = {s.r_squared:.9f}',
                    f'r_a = {s.r_a_n_m.min():g}..{s.r_a_n_m.max():g} N m ({len(s.r_a_n_m)} values),'
                    f' {s.duration_s - s.attack_start_s:g} s after the injection; slope '
                    f'{math.degrees(s.slope_rad_per_n_m):.2f} deg/(N m)',
                    'spacecraft sweep attack-magnitude --out DIR')


@_measurement
def attack_magnitude_figure(bench: Bench) -> Measured:
    from spacecraft_nodes.encoding.plots import plot_attack_magnitude_sweep

    s = bench.once('iss', lambda: _iss(bench))
    path = bench.figure('attack_magnitude_sweep.png')
    plot_attack_magnitude_sweep(s, path=path)
    return Measured(True, 'drawn', f'{len(s.r_a_n_m)} values of r_a',
                    'spacecraft sweep attack-magnitude', path)


RECOVERY_BAND = 0.02
"""Recovered once the attack's deviation stays within this fraction of its peak (the +/-2 % band
of the report's settling time)."""


def sampled_loop_matrix(A, B, C, K, L, link_period_s: float) -> np.ndarray:
    """The un-attacked encoding loop over one link period as ``z_{n+1} = M z_n``, ``z = [x; x_hat]``.

    Plant ``x' = A x + B u_n`` and observer ``x_hat' = A x_hat + B u_n + L nu_n`` with
    ``u_n = -K x_hat_n`` and ``nu_n = C (x_n - x_hat_n)`` held over the period (the link
    schedule of :mod:`~spacecraft_nodes.encoding.core.continuous_loop`; the encoding factors
    cancel).  With ``(Phi, [Gamma, Gamma_L]) = zoh(A, [B, L], T)``::

        M = [[Phi, -Gamma K], [Gamma_L C, Phi - Gamma K - Gamma_L C]].
    """
    from spacecraft_nodes.core.model import discretize_expm

    A, B, C, K, L = (np.asarray(v, dtype=float) for v in (A, B, C, K, L))
    Phi, G = discretize_expm(A, np.hstack([B, L]), link_period_s)
    Gamma, Gamma_L = G[:, :B.shape[1]], G[:, B.shape[1]:]
    return np.block([[Phi, -Gamma @ K], [Gamma_L @ C, Phi - Gamma @ K - Gamma_L @ C]])


PREDICTION_LIMIT_S = 1e4
"""How far past the run the recursion is followed, at most, looking for the recovery."""


def _propagate(M, z0, n: int) -> np.ndarray:
    """``z_0, M z_0, ..., M^n z_0`` as rows."""
    z = np.empty((n + 1, len(z0)))
    z[0] = z0
    for i in range(n):
        z[i + 1] = M @ z[i]
    return z


def recovery_run(attack_start_s: float, attack_end_s: float, duration_s: float,
                 record_every: int = 10) -> dict:
    """The stoppable Lemma-1 attack on the encoding layer's loop, and the loop's recovery after it.

    One batch of four runs (encoding on / off, each without and with the attack
    ``[attack_start_s, attack_end_s)``, 1 N m on pitch); the attack's effect is the deviation
    ``dz = z_attacked - z_clean`` of ``z = [x; x_hat]``.  From the end on nothing is injected
    and the loop is linear, so ``dz(t_e + n T) = M^n dz(t_e)`` (:func:`sampled_loop_matrix`):
    the prediction the run is checked against, continued past the run's horizon to where the
    pitch deviation stays within :data:`RECOVERY_BAND` of its peak.
    """
    from spacecraft_nodes.encoding.core.continuous_loop import ContinuousLoopConfig, simulate_batch
    from spacecraft_nodes.encoding.core.stealthy_attack import StealthyAttackParameters
    from spacecraft_nodes.core.control import DAMPING_RATIO, NATURAL_FREQUENCY_RAD_S
    from spacecraft_nodes.core.model import continuous_model
    from spacecraft_nodes.core.sensors import sensor_suite

    base = ContinuousLoopConfig(duration_s=duration_s, record_every=record_every)
    attack = StealthyAttackParameters(start_time_s=attack_start_s, end_time_s=attack_end_s)
    res = simulate_batch([base, replace(base, attack=attack), replace(base, encoding_enabled=False),
                          replace(base, encoding_enabled=False, attack=attack)])
    A, B, _ = continuous_model(base.inertia_kg_m2)
    C = np.asarray(sensor_suite(base.sensor_suite).C)
    T = base.link_period_s
    M_rec = np.linalg.matrix_power(sampled_loop_matrix(A, B, C, res.K, res.L, T), record_every)
    # recovered: in the band for one time constant of the PD loop, 1 / (zeta w_n)
    n_tail = int(round(1.0 / (DAMPING_RATIO * NATURAL_FREQUENCY_RAD_S) / (T * record_every)))
    t = res.t
    k_end = int(np.argmin(np.abs(t - attack_end_s)))
    if abs(t[k_end] - attack_end_s) > 1e-9:
        raise ValueError(f'the attack end {attack_end_s:g} s is not a recorded sample')
    out = {'t': t, 'attack_start_s': attack_start_s, 'attack_end_s': attack_end_s,
           'duration_s': duration_s, 'k_end': k_end, 'link_period_s': T}
    for name, clean, hit in (('encoded', 0, 1), ('classical', 2, 3)):
        dz = np.concatenate([res.x[:, hit] - res.x[:, clean],
                             res.x_hat[:, hit] - res.x_hat[:, clean]], axis=1)
        p = _propagate(M_rec, dz[k_end], len(t) - 1 - k_end)    # to the run's horizon
        while len(p) * T * record_every < PREDICTION_LIMIT_S:   # then on until recovered
            peak = max(np.abs(dz[:, 4]).max(), np.abs(p[:, 4]).max())
            if len(p) > n_tail and np.all(np.abs(p[-n_tail:, 4]) <= RECOVERY_BAND * peak):
                break
            p = np.vstack([p, _propagate(M_rec, p[-1], n_tail)[1:]])
        t_pred = attack_end_s + np.arange(len(p)) * T * record_every
        peak = max(np.abs(dz[:, 4]).max(), np.abs(p[:, 4]).max())
        after = slice(k_end, None)
        gap = dz[after] - p[:len(t) - k_end]
        out[name] = {
            'dz': dz, 'dtheta': dz[:, 4], 'dtheta_hat': dz[:, 10], 'predicted_t': t_pred,
            'predicted_dtheta': p[:, 4], 'peak_rad': float(peak),
            'at_end_rad': float(dz[k_end, 4]),
            'prediction_gap_rad': float(np.abs(gap).max()),
            'observer_gap_rad': np.abs(dz[:, 4] - dz[:, 10]),
            'recovered_after_s': below_from_s(t_pred, np.abs(p[:, 4]), RECOVERY_BAND * peak) - attack_end_s,
            'measured_recovered_after_s': below_from_s(t[after], np.abs(dz[after, 4]),
                                                       RECOVERY_BAND * peak) - attack_end_s}
    return out


def _recovery(bench: Bench) -> dict:
    if bench.quick:
        return recovery_run(3.5, 4.5, 8.0)
    return recovery_run(ENCODING_ATTACK_S, ENCODING_DURATION_S, 100.0)


@_measurement
def recovery_after_attack(bench: Bench) -> Measured:
    """The loop once the attack stops (``stealthy_attack.end_s``): the observer sees the true
    deviation again and the PD law brings the plant back to the un-attacked trajectory."""
    d = bench.once('recovery', lambda: _recovery(bench))
    T_rec = float(d['t'][1] - d['t'][0])
    steps = int(round((d['duration_s'] - d['attack_end_s']) / d['link_period_s']))
    parts, ok = [], True
    for name in ('encoded', 'classical'):
        r = d[name]
        # the loop after the end is the linear recursion: float64 rounding, ~64 eps per link
        # period (encoder/decoder factor, RK4 sub-steps), accumulated over the steps
        tol = 64 * np.finfo(float).eps * max(steps, 1) * r['peak_rad']
        k = d['k_end']
        gap = r['observer_gap_rad']
        closed = below_from_s(d['t'][k:], gap[k:], 0.01 * gap[k]) - d['attack_end_s']
        measured = r['measured_recovered_after_s']
        agree = r['prediction_gap_rad'] <= tol
        recovered = math.isfinite(r['recovered_after_s'])
        ok &= agree and recovered and abs(r['predicted_dtheta'][-1]) <= RECOVERY_BAND * r['peak_rad']
        parts.append(
            f"{name}: pitch off the un-attacked run by {math.degrees(r['at_end_rad']):.1f} deg at "
            f"the end (peak {math.degrees(r['peak_rad']):.1f} deg), the estimate's gap to it "
            f"below 1 % {closed:.2f} s after the end, back within {RECOVERY_BAND:.0%} of the peak "
            f"{r['recovered_after_s']:.1f} s after the end"
            + (f" (in the run: {measured:.1f} s)" if math.isfinite(measured) else
               f" (predicted past the run's {d['duration_s']:g} s)")
            + f"; the run equals the linear recursion to {r['prediction_gap_rad']:.1e} rad "
            f"(tolerance {tol:.1e})")
    enc = d['encoded']
    return Measured(ok, f"recovered {enc['recovered_after_s']:.1f} s after the end" if ok else
                    'does not recover',
                    f"continuous loop, 1 kHz link, x(0) = (5, -3, 2) deg, noise off, Lemma-1 "
                    f"attack 1 N m on pitch from {d['attack_start_s']:g} s to "
                    f"{d['attack_end_s']:g} s (stealthy_attack.end_s), run to "
                    f"{d['duration_s']:g} s, recorded every {T_rec * 1e3:.0f} ms; deviation = "
                    f"attacked - un-attacked run; after the end z(n+1) = M z(n) "
                    f"(measure.sampled_loop_matrix) predicts it; " + '; '.join(parts),
                    'spacecraft run stealthy_attack_encoded --in-process --set duration_s=100 '
                    '--set stealthy_attack.end_s=10  (and encoding.enabled=false)')
