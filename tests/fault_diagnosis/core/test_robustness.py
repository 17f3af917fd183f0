"""Closed-loop simulation and the inertia sweep (spacecraft_nodes.fault_diagnosis.core.robustness)."""
import math

import numpy as np
import pytest

from spacecraft_nodes.fault_diagnosis.core.faults import FaultSchedule
from spacecraft_nodes.fault_diagnosis.core.metrics import score_faults
from spacecraft_nodes.fault_diagnosis.core.robustness import (InertiaSweepConfig, SWEEP_DELTAS, inertia_sweep,
                                              simulate_closed_loop)
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.fault_diagnosis.core.uio import UIOParameters, channel_noise_sigma
from spacecraft_nodes.fault_diagnosis.plots import plot_fault_reconstruction, plot_inertia_sweep

SIX = sensor_suite('six')
SIGMA = channel_noise_sigma(SIX)
DELTAS = (-0.6, -0.3, 0.0, 0.3, 0.6)


@pytest.fixture(scope='module')
def sweep():
    # the CLI's protocol (10 deg slew on every axis, noise, no fault) with five deltas and the
    # step at 10 s; +60 % settles ~76 s after the step
    return inertia_sweep(InertiaSweepConfig(deltas=DELTAS, step_time_s=10.0, duration_s=100.0))


def test_default_sweep_spans_minus_to_plus_sixty_percent():
    assert SWEEP_DELTAS[0] == -0.6 and SWEEP_DELTAS[-1] == 0.6 and len(SWEEP_DELTAS) == 13


def test_every_delta_is_stable_and_settles(sweep):
    assert sweep.all_stable and sweep.all_settled
    for case in sweep.cases:
        # true loop per axis: w = w_n / sqrt(1 + d), zeta = zeta_n / sqrt(1 + d)
        zeta = 0.8 / math.sqrt(1.0 + case.delta)
        expected = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)) if zeta < 1 else 0.0
        np.testing.assert_allclose(case.overshoot_pct, expected, atol=0.3)
        assert case.spectral_radius < 0.996
    assert sweep.cases[-1].overshoot_pct.max() == pytest.approx(7.7, abs=0.3)  # report: ~8 %


def test_worst_fault_free_residual_stays_below_mu_for_every_delta(sweep):
    assert sweep.worst_ratio < 0.9             # noisy run, the statistic the detector thresholds
    assert sweep.worst_ratio_noise_free < 0.3  # model error alone
    assert all(case.false_alarms == 0 for case in sweep.cases)
    # the residual grows with |delta| (noise-free) ...
    clean = [np.max(c.worst_residual_noise_free / sweep.thresholds) for c in sweep.cases]
    assert clean[2] == pytest.approx(0.0, abs=1e-9) and clean[0] > clean[1] > 0 and clean[4] > clean[3] > 0
    # ... because the robust observer learns the effectiveness error eta = -delta / (1 + delta)
    for case in sweep.cases:
        np.testing.assert_allclose(case.eta_hat, -case.delta / (1 + case.delta), atol=0.02)


def test_the_design_model_alone_would_carry_the_inertia_error(sweep):
    """The nominal (design-inertia) observer is off by ~|delta| x slew, which is why the residual
    comes from the robust observer: an open-loop simulation would read 6 deg at +60 %."""
    for case in sweep.cases:
        assert np.degrees(case.worst_nominal_error_noise_free[3:]).max() == \
            pytest.approx(10.0 * abs(case.delta), rel=0.1, abs=1e-9)


def test_rows_for_a_table(sweep):
    rows = sweep.rows()
    assert [r['delta_pct'] for r in rows] == [-60.0, -30.0, 0.0, 30.0, 60.0]
    assert set(rows[0]) >= {'stable', 'settled', 'overshoot_pct', 'settling_time_s',
                            'worst_residual_over_mu', 'worst_residual_over_mu_noise_free',
                            'false_alarms', 'nominal_error_deg'}
    assert all(r['stable'] and r['settled'] and r['worst_residual_over_mu'] < 1 for r in rows)


def test_a_faulty_and_a_fault_free_run_share_the_sensor_noise():
    schedule = FaultSchedule.from_specs(
        [dict(kind='bias', channel='gyro_q', start_s=5.0, magnitude_deg=0.3)], SIX)
    faulty = simulate_closed_loop(10.0, schedule=schedule, seed=3)
    clean = simulate_closed_loop(10.0, seed=3)
    np.testing.assert_array_equal(faulty.y[:51] - faulty.a_true[:51], clean.y[:51])
    assert faulty.fault_active[50:, 1].all() and not faulty.fault_active[:50].any()


def test_unmodelled_gyroscopic_torque_does_not_raise_a_false_alarm():
    """Nonlinear truth (Euler's equations): a yaw-gyro bias rotates the craft in yaw while the
    pitch-angle fault tilts it, and the coupling (I_y - I_z)/I_x q r reaches roll.  The robust
    observer's small acceleration noise absorbs it; without it, roll alarms after ~50 s."""
    schedule = FaultSchedule.from_specs(
        [dict(kind='bias', channel='gyro_r', start_s=40.0, magnitude_deg=0.3),
         dict(kind='bias', channel='angle_theta', start_s=40.0, magnitude_deg=0.5)], SIX)
    for accel, alarms in ((1e-5, {'gyro_r', 'angle_theta'}),
                          (0.0, {'gyro_r', 'angle_theta', 'angle_phi'})):
        run = simulate_closed_loop(100.0, schedule=schedule, plant_model='nonlinear',
                                   integration_substeps=1, seed=17,
                                   uio_params=UIOParameters(unmodelled_acceleration_sigma_rad_s2=accel))
        assert {e.channel_name for e in run.events if e.kind == 'alarm'} == alarms
        score = score_faults(run.time_s, run.a_true, run.a_hat, run.events, noise_sigma=SIGMA)
        assert score.false_alarms == len(alarms) - 2


def test_figures_show_the_sweep_and_the_reconstruction(sweep, tmp_path, saved_figures):
    """The sweep figure: one pitch step response per delta (in deg) and, per delta, the worst
    fault-free residual over mu; the reconstruction figure: y, x_hat, a_hat and a in deg/s."""
    from tests.figures import lines

    path = plot_inertia_sweep(sweep, tmp_path / 'sweep.png')
    assert path.stat().st_size > 0
    left, right = saved_figures[path.resolve()].axes
    curves = lines(left)
    for case in sweep.cases:
        t, y = curves[f'{100 * case.delta:+.0f} %']
        np.testing.assert_array_equal(t, case.time_s)
        np.testing.assert_allclose(y, np.degrees(case.angles[:, 1]))
    deltas = np.array([c.delta for c in sweep.cases])
    x, y = lines(right)['with noise (detector statistic)']
    np.testing.assert_allclose(x, 100 * deltas)
    np.testing.assert_allclose(y, [np.max(c.worst_residual / sweep.thresholds) for c in sweep.cases])
    x, y = lines(right)['noise-free (model error)']
    np.testing.assert_allclose(y, [np.max(c.worst_residual_noise_free / sweep.thresholds)
                                   for c in sweep.cases])
    np.testing.assert_array_equal(lines(right)['threshold μ'][1], [1.0, 1.0])
    assert left.get_ylabel() == 'pitch angle (deg)' and right.get_xlabel() == 'inertia error δ (%)'

    schedule = FaultSchedule.from_specs(
        [dict(kind='bias', channel='gyro_q', start_s=4.0, magnitude_deg=0.3)], SIX)
    run = simulate_closed_loop(8.0, schedule=schedule)
    path = plot_fault_reconstruction(run.time_s, run.y[:, 1], run.x_hat[:, 1], run.a_hat[:, 1],
                                     run.a_true[:, 1], tmp_path / 'fig' / 'scenario1.png',
                                     truth=run.x[:, 1])
    assert path.stat().st_size > 0
    top, bottom = saved_figures[path.resolve()].axes
    for ax, label, values in ((top, 'measured', run.y[:, 1]), (top, 'true', run.x[:, 1]),
                              (top, 'UIO estimate', run.x_hat[:, 1]),
                              (bottom, 'â (reconstructed)', run.a_hat[:, 1]),
                              (bottom, 'injected fault', run.a_true[:, 1])):
        t, y = lines(ax)[label]
        np.testing.assert_array_equal(t, run.time_s)
        np.testing.assert_allclose(y, np.degrees(values), err_msg=label)
    # the injected fault as drawn: 0 before 4 s, 0.3 deg/s from 4 s on
    t, a = lines(bottom)['injected fault']
    np.testing.assert_allclose(a[t >= 4.0 - 1e-9], 0.3)
    assert not a[t < 4.0 - 1e-9].any()
    assert top.get_ylabel() == 'pitch rate (deg/s)' and bottom.get_ylabel() == 'fault (deg/s)'


def test_bad_arguments():
    with pytest.raises(ValueError, match='delta'):
        simulate_closed_loop(1.0, delta=-1.0)
    with pytest.raises(ValueError, match='deltas'):
        InertiaSweepConfig(deltas=(float('nan'),))
    with pytest.raises(ValueError, match='step_time_s'):
        InertiaSweepConfig(step_time_s=200.0)
