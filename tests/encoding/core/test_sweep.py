"""Sweeps over eps and r_a, the pure metrics used by `spacecraft analyze`, and the figures."""
import numpy as np
import pytest

from spacecraft_nodes.core.detector import CalibratedThreshold
from spacecraft_nodes.encoding.core.continuous_loop import ContinuousLoopConfig
from spacecraft_nodes.encoding.core.metrics import (
    FLOAT64_RESOLUTION, MetricsError, alarm_latch_times, detection_delay_s, encoding_summary,
    false_alarm_times, first_crossing_time, peak_deviation, relative_trajectory_difference,
    residual_floor, residual_jump_decades, sync_error_at, sync_error_at_0_3s)
from spacecraft_nodes.encoding.core.sweep import (
    fit_line, sweep_attack_config, sweep_attack_magnitude, sweep_epsilon)
from spacecraft_nodes.encoding.core.stealthy_attack import StealthyAttackParameters

T_ATTACK = 1.7
EPS = (1e-9, 1e-7, 1e-5, 1e-3, 0.05, 0.15, 0.2, 0.3)
R_A = (0.5, 1.0, 2.0, 4.0)


def _base():
    return ContinuousLoopConfig(duration_s=2.0, encoding_start_s=1.5,
                                detector=CalibratedThreshold(calibration_window_s=0.2))


def _attack():
    return StealthyAttackParameters(r_a_n_m=1.0, target_axis='pitch', start_time_s=T_ATTACK)


@pytest.fixture(scope='module')
def eps_sweep():
    return sweep_epsilon(EPS, _base(), _attack(), post_attack_s=0.3, jump_post_window_s=0.3)


@pytest.fixture(scope='module')
def r_a_sweep():
    return sweep_attack_magnitude(R_A, _base(), _attack(), post_attack_s=0.3)


def test_peak_residual_grows_with_eps_linearly_at_small_eps(eps_sweep):
    s = eps_sweep
    assert np.all(np.diff(s.peak_residual) > 0)
    small = s.eps <= 1e-3
    ratio = s.peak_residual[small] / s.eps[small]
    assert np.ptp(ratio) < 0.02 * ratio.mean()


def test_detection_delay_falls_with_eps_and_0_15_is_fast_within_the_guard(eps_sweep):
    s = eps_sweep
    delay = np.nan_to_num(s.detection_delay_s, nan=np.inf)
    assert np.all(np.diff(delay) <= 1e-12)                  # non-increasing in eps
    assert not np.isfinite(delay[0])                        # eps = 1e-9: below mu, missed
    i = EPS.index(0.15)
    assert delay[i] <= 0.05 and s.fast[i] and s.within_guard[i]
    assert delay[i] == pytest.approx(s.link_period_s)       # the first sample after t_s
    assert s.fast_region_eps_min <= 1e-5
    assert np.all(s.residual_jump_decades[s.fast] > 5)
    j = EPS.index(0.3)                                      # beyond the guard-free depth
    assert not s.within_guard[j] and s.encoder_guard_count[j] > 0
    assert s.encoder_guard_count[i] == 0 and s.decoder_guard_count[i] == 0
    d = s.to_dict()
    assert d['eps'][i] == 0.15 and d['detection_delay_s'][0] is None


def test_peak_attitude_deviation_is_linear_in_r_a(r_a_sweep):
    s = r_a_sweep
    assert s.r_squared > 1 - 1e-9
    assert abs(s.intercept_rad) < 1e-9 * s.peak_attitude_deviation_rad.max()
    assert np.allclose(s.peak_attitude_deviation_rad / s.r_a_n_m, s.slope_rad_per_n_m,
                       rtol=1e-9)
    assert np.all(s.detection_delay_s <= 0.05)
    assert np.all(s.peak_estimate_deviation_rad < 0.2 * s.peak_attitude_deviation_rad)
    assert s.to_dict()['r_squared'] == s.r_squared


def test_sweep_config_defaults():
    cfg = sweep_attack_config(post_attack_s=1.0)
    assert cfg.attack.start_time_s == pytest.approx(cfg.detector_armed_from_s + 0.5)
    assert cfg.duration_s == pytest.approx(cfg.attack.start_time_s + 1.0)
    assert cfg.encoding_enabled


def test_fit_line():
    slope, intercept, r2 = fit_line([0, 1, 2, 3], [1, 3, 5, 7])
    assert (slope, intercept, r2) == pytest.approx((2.0, 1.0, 1.0))
    assert fit_line([0, 1, 2, 3], [0, 1, 0, 1])[2] < 0.5


# --------------------------------------------------------------------------- metrics

def test_sync_error_windows():
    t = np.arange(0, 1.0, 1e-3)
    xi = np.sin(t)
    xi_hat = xi + np.exp(-20 * t)
    assert sync_error_at_0_3s(t, xi, xi_hat) == pytest.approx(np.exp(-20 * 0.3), rel=1e-9)
    assert sync_error_at(t, xi, xi_hat, 0.6) == pytest.approx(np.exp(-20 * 0.6), rel=1e-9)
    assert sync_error_at_0_3s(t + 10.0, xi, xi_hat) == pytest.approx(np.exp(-20 * 0.3), rel=1e-9)
    with pytest.raises(MetricsError, match='no samples in the sync window'):
        sync_error_at(t, xi, xi_hat, 5.0)


def test_residual_floor_and_jump_definitions():
    t = np.arange(0, 2.0, 1e-3)
    r = np.where(t < 1.0, 1e-15, 1e-3)
    assert residual_floor(t, r, 1.0) == pytest.approx(1e-15)
    assert residual_jump_decades(t, r, 1.0) == pytest.approx(12.0)
    # an exactly zero floor is bounded by the float64 resolution of the measurements
    r0 = np.where(t < 1.0, 0.0, 1e-3)
    y = np.full((t.size, 6), 0.1)
    res = FLOAT64_RESOLUTION * np.linalg.norm(y[0])
    assert residual_floor(t, r0, 1.0, y=y) == pytest.approx(res)
    assert residual_jump_decades(t, r0, 1.0, y=y) == pytest.approx(np.log10(1e-3 / res))
    assert residual_jump_decades(t, r0, 1.0) == pytest.approx(np.log10(1e-3 / FLOAT64_RESOLUTION))


def test_alarm_metrics():
    t = np.arange(0, 1.0, 0.1)
    alarm = np.array([0, 1, 0, 0, 0, 0, 1, 1, 1, 1], dtype=bool)
    assert alarm_latch_times(t, alarm) == pytest.approx([0.1, 0.6])
    assert detection_delay_s(t, alarm, 0.5) == pytest.approx(0.1)
    assert false_alarm_times(t, alarm, 0.5) == pytest.approx([0.1])
    assert detection_delay_s(t, np.zeros(10, bool), 0.5) is None
    assert first_crossing_time(t, np.linspace(0, 1, 10), 0.5, 0.0) == pytest.approx(0.5)
    with pytest.raises(MetricsError, match=r'alarm has shape \(5,\), time has \(10,\)'):
        alarm_latch_times(t, alarm[:5])


def test_trajectory_metrics():
    x = np.ones((5, 6))
    assert relative_trajectory_difference(x * (1 + 1e-12), x) == pytest.approx(1e-12)
    assert peak_deviation(x + np.arange(6), x, index=4) == 4.0
    with pytest.raises(MetricsError, match='identically zero'):
        relative_trajectory_difference(x, 0 * x)


def test_encoding_summary_block():
    t = np.arange(0, 2.0, 1e-3)
    xi = np.sin(30 * t)
    r = np.where(t < 1.0, 1e-15, 1e-4)
    alarm = t >= 1.001
    out = encoding_summary(t, xi, xi, r, {'residual': alarm}, t_attack_s=1.0)
    enc = out['encoding']
    assert enc['sync_error_at_0_3s'] == 0.0
    assert enc['residual_jump_decades'] == pytest.approx(11.0)
    assert enc['detection_delay_s'] == pytest.approx(0.001)
    assert out['alarms']['residual'] == pytest.approx([1.001])
    none = encoding_summary(t, xi, xi, r, alarm)
    assert none['encoding']['detection_delay_s'] is None


# --------------------------------------------------------------------------- figures

def test_figures_show_the_data_they_are_given(tmp_path, eps_sweep, r_a_sweep):
    """Each figure's lines carry the arrays passed in (angles converted to degrees), the
    log panels the absolute error, and the titles and axis labels name what is shown."""
    from spacecraft_nodes.encoding.core.chua import simulate_sync
    from spacecraft_nodes.encoding.plots import (
        plot_attack_magnitude_sweep, plot_encoding_comparison, plot_epsilon_sweep, plot_sync)
    from tests.figures import lines, texts

    s = simulate_sync(0.4)
    fig = plot_sync(s.t, s.xi, s.xi_hat, tmp_path / 'sync.png')
    assert (tmp_path / 'sync.png').stat().st_size > 0
    top, bottom = fig.axes
    (x, y), (_, y_hat) = lines(top)[r'master $\xi$'], lines(top)[r'slave $\hat\xi$']
    np.testing.assert_array_equal(x, s.t)
    np.testing.assert_array_equal(y, s.xi)
    np.testing.assert_array_equal(y_hat, s.xi_hat)
    err = np.abs(s.xi - s.xi_hat)
    _, y_err = lines(bottom)[r'$|\xi - \hat\xi|$']
    np.testing.assert_array_equal(y_err[err > 0], err[err > 0])
    assert bottom.get_yscale() == 'log' and 'synchronisation' in top.get_title()

    t = np.linspace(0, 1, 100)
    r_off, r_on = np.zeros(100), np.where(t > 0.5, 1e-3, 0.0)
    fig = plot_encoding_comparison(t, r_off, r_on, 1e-10, 0.1 * t, 0.2 * t, 0 * t, 0.01 * t,
                                   t_attack_s=0.5, path=tmp_path / 'cmp.png')
    ax_r, ax_x, ax_e = fig.axes
    _, on = lines(ax_r)['encoding on']
    np.testing.assert_array_equal(on[r_on > 0], 1e-3)
    np.testing.assert_allclose(lines(ax_x)['encoding off'][1], np.rad2deg(0.1 * t))
    np.testing.assert_allclose(lines(ax_x)['encoding on'][1], np.rad2deg(0.2 * t))
    np.testing.assert_allclose(lines(ax_e)['encoding on'][1], np.rad2deg(0.01 * t))
    mu_line = lines(ax_r)[r'$\mu$ = 1.0e-10']
    np.testing.assert_array_equal(mu_line[1], [1e-10, 1e-10])
    assert texts(fig)['ylabels'] == [r'$\|y - C\hat x\|$', r'true $\theta$ (deg)',
                                     r'estimate $\hat\theta$ (deg)']

    fig = plot_epsilon_sweep(eps_sweep, tmp_path / 'eps.png')
    ax_p, ax_d = fig.axes
    keep = eps_sweep.eps > 0
    x, y = lines(ax_p)['peak residual']
    np.testing.assert_array_equal(x, eps_sweep.eps[keep])
    np.testing.assert_array_equal(y, eps_sweep.peak_residual[keep])
    detected = keep & np.isfinite(eps_sweep.detection_delay_s)
    x, y = lines(ax_d)['detection delay']
    np.testing.assert_array_equal(x, eps_sweep.eps[detected])
    np.testing.assert_array_equal(y, eps_sweep.detection_delay_s[detected])
    assert ax_p.get_xscale() == ax_p.get_yscale() == 'log'
    assert texts(fig)['xlabels'][-1] == r'$\varepsilon$'

    fig = plot_attack_magnitude_sweep(r_a_sweep, tmp_path / 'ra.png')
    (ax,) = fig.axes
    x, y = lines(ax)['peak deviation']
    np.testing.assert_array_equal(x, r_a_sweep.r_a_n_m)
    np.testing.assert_allclose(y, np.rad2deg(r_a_sweep.peak_attitude_deviation_rad))
    gx, gy = lines(ax)[f'fit, $R^2$ = {r_a_sweep.r_squared:.6f}']
    np.testing.assert_allclose(gy, np.rad2deg(r_a_sweep.slope_rad_per_n_m * gx + r_a_sweep.intercept_rad))
    assert ax.get_xlabel() == r'$r_a$ (N m)' and ax.get_ylabel() == 'peak pitch deviation (deg)'
    for name in ('sync', 'cmp', 'eps', 'ra'):
        assert (tmp_path / f'{name}.png').stat().st_size > 0
