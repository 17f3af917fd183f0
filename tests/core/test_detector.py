"""Residual-to-alarm detector (spacecraft_nodes.core.detector)."""
import math

import numpy as np
import pytest

from spacecraft_nodes.core.detector import (CalibratedThreshold, Detector, DetectorError, DetectorParameters,
                                            confirmed_residual, false_alarm_rate, robust_sigma,
                                            thresholds_from_noise)
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.fault_diagnosis.core.uio import channel_noise_sigma

TS = 0.1
SIGMA = channel_noise_sigma(sensor_suite('six'))  # 0.05 deg/s gyros, 0.01 deg angles


def feed(detector, residuals, t0=0.0):
    events = []
    for k, r in enumerate(residuals):
        events += detector.update(t0 + k * TS, r)
    return events


def test_threshold_rule_k_sigma_with_floor():
    np.testing.assert_allclose(thresholds_from_noise([1.0, 2.0], 4.0), [4.0, 8.0])
    np.testing.assert_allclose(thresholds_from_noise([1.0, 0.0], 4.0, floor=5.0), [5.0, 5.0])
    np.testing.assert_allclose(thresholds_from_noise([1.0, 2.0], 3.0, floor=[0.0, 7.0]), [3.0, 7.0])
    with pytest.raises(DetectorError, match='zero'):
        thresholds_from_noise([1.0, 0.0])
    with pytest.raises(DetectorError, match='finite'):
        thresholds_from_noise([1.0, float('nan')])
    with pytest.raises(DetectorError, match='floor'):
        thresholds_from_noise([1.0], floor=-1.0)


def test_false_alarm_numbers_behind_the_defaults():
    p = math.erfc(4 / math.sqrt(2))
    assert p == pytest.approx(6.334e-5, rel=1e-3)
    assert false_alarm_rate(4.0, 2, 6000, 6) == pytest.approx(36000 * p**2)
    assert false_alarm_rate(4.0, 2, 6000, 6) < 2e-4
    assert false_alarm_rate(4.0, 1, 6000, 6) > 2.0      # without confirmation: ~2 per 10 min
    assert false_alarm_rate(5.0, 1, 6000, 6) == pytest.approx(0.0206, rel=0.01)


def test_confirmation_needs_consecutive_exceedances():
    det = Detector.from_noise([1.0, 1.0])  # mu = 4
    events = feed(det, [[5, 0], [0, 0], [5, 0], [0, 0]])
    assert events == [] and not det.active.any()
    events = feed(det, [[5, 0], [5, 0]], t0=1.0)
    assert [(e.kind, e.channel, e.t_s, e.onset_s) for e in events] == [('alarm', 0, 1.1, 1.0)]
    assert det.isolated == (0,) and det.isolated_names == ('0',)


def test_isolation_latching_and_clear_event():
    det = Detector.from_noise([1.0, 1.0, 1.0], DetectorParameters(clear_hold_s=1.0),
                              channel_names=['a', 'b', 'c'])
    events = feed(det, [[0, 9, 0]] * 3 + [[0, 9, 9]] * 3)
    assert [(e.kind, e.channel_name) for e in events] == [('alarm', 'b'), ('alarm', 'c')]
    assert det.isolated == (1, 2)
    # residual of b back below mu: cleared only after 1 s of quiet (11 samples: 0.0 .. 1.0 s)
    events = feed(det, [[0, 0, 9]] * 10, t0=10.0)
    assert events == [] and det.isolated == (1, 2)
    events = det.update(11.0, [0, 0, 9])
    assert [(e.kind, e.channel_name, e.onset_s) for e in events] == [('cleared', 'b', 10.0)]
    assert det.isolated == (2,)
    assert det.latched.tolist() == [False, True, True]
    det.reset()
    assert not det.latched.any() and not det.active.any()


def test_an_intermittent_fault_with_short_off_phase_keeps_one_alarm():
    det = Detector.from_noise([1.0])  # clear hold 2 s
    pattern = ([[9]] * 10 + [[0]] * 10) * 5  # 1 s on, 1 s off
    events = feed(det, pattern)
    assert [e.kind for e in events] == ['alarm']
    events = feed(det, [[0]] * 25, t0=20.0)
    assert [e.kind for e in events] == ['cleared']


def test_ten_minutes_of_noise_raise_no_alarm_but_would_without_confirmation():
    rng = np.random.default_rng(2024)
    residuals = rng.standard_normal((6000, 6)) * SIGMA
    det = Detector.from_noise(SIGMA)
    assert feed(det, residuals) == []
    assert np.all(confirmed_residual(residuals).max(axis=0) < det.thresholds)
    eager = Detector.from_noise(SIGMA, DetectorParameters(confirm_samples=1))
    assert len(feed(eager, residuals)) >= 1


def test_confirmation_costs_one_sample_on_a_six_sigma_bias():
    """A 0.3 deg/s bias on a 0.05 deg/s gyro: alarm at the 2nd faulty sample in ~95 % of cases."""
    rng = np.random.default_rng(5)
    delays = []
    for _ in range(400):
        det = Detector.from_noise([1.0])
        r = 6.0 + rng.standard_normal(10)
        delays.append(next(k for k in range(10) if det.update(k * TS, [r[k]])))
    delays = np.array(delays)
    assert np.mean(delays == 1) > 0.93 and delays.max() <= 4


def test_confirmed_residual_is_the_statistic_the_detector_thresholds():
    """Channels alarm exactly where ``max_k min(|r(k)|, |r(k-1)|) > mu``, whatever the sign.

    At 1.5 sigma per unit the confirmed residual stays below mu = 4 on channels 0-2 (max 3.08);
    channel 3 carries two consecutive samples of +5 then -5 (|r| confirms across the sign change),
    channel 4 the mirror image -r of a 3-sigma channel that crosses 4 only on negative samples.
    """
    rng = np.random.default_rng(9)
    r = rng.standard_normal((500, 5)) * 1.5
    r[:, 3] = np.clip(r[:, 3], -3.0, 3.0)
    r[200:202, 3] = [5.0, -5.0]
    r[:, 4] = -np.abs(rng.standard_normal(500)) * 3.0
    c = confirmed_residual(r, 2)
    np.testing.assert_allclose(c[1:], np.minimum(np.abs(r[1:]), np.abs(r[:-1])))
    np.testing.assert_allclose(c[0], np.abs(r[0]))
    expected = set(np.flatnonzero(c.max(axis=0) > 4.0).tolist())
    assert 3 in expected and 4 in expected and not expected & {0, 1, 2}
    det = Detector.from_noise([1.0] * 5)
    alarmed = {e.channel for e in feed(det, r) if e.kind == 'alarm'}
    assert alarmed == expected


def test_negative_residuals_alarm_and_a_residual_at_mu_is_not_an_exceedance():
    """The test is ``|r| > mu``: -5 exceeds mu = 4 as +5 does; exactly 4 does not."""
    det = Detector.from_noise([1.0, 1.0, 1.0])
    events = feed(det, [[-5, 4, 5], [-5, -4, -5]])
    assert [(e.kind, e.channel, e.residual) for e in events] == [('alarm', 0, -5.0), ('alarm', 2, -5.0)]
    # at mu the residual is quiet: the alarm on channel 0 clears after the 2-s hold (21 samples)
    events = feed(det, [[4, 4, 5]] * 21, t0=1.0)
    assert [(e.kind, e.channel, e.onset_s) for e in events] == [('cleared', 0, 1.0)]
    assert det.isolated == (2,)


def test_the_floor_raises_a_threshold_that_k_sigma_would_set_lower():
    """sigma = 0.01, k = 4: k sigma = 0.04 < floor 0.5, so mu = 0.5 and a 0.3 residual is quiet."""
    det = Detector.from_noise([0.01, 0.01], DetectorParameters(floor=[0.5, 0.0]))
    np.testing.assert_allclose(det.thresholds, [0.5, 0.04])
    events = feed(det, [[0.3, 0.3]] * 3)
    assert [(e.kind, e.channel) for e in events] == [('alarm', 1)]
    np.testing.assert_allclose(thresholds_from_noise([0.2, 0.01], 4.0, floor=0.5), [0.8, 0.5])


def test_robust_sigma_ignores_outliers():
    rng = np.random.default_rng(1)
    r = rng.standard_normal((4000, 2)) * [0.5, 2.0]
    r[::100] = 1e3
    np.testing.assert_allclose(robust_sigma(r), [0.5, 2.0], rtol=0.05)


def test_nan_means_no_sample_and_bad_input_is_rejected():
    det = Detector.from_noise([1.0, 1.0])
    feed(det, [[5, 0], [float('nan'), 0], [5, 0]])
    assert det.isolated == (0,)  # the NaN sample neither confirmed nor broke the run
    with pytest.raises(DetectorError, match='infinite'):
        det.update(1.0, [float('inf'), 0])
    with pytest.raises(DetectorError, match='shape'):
        det.update(1.0, [0, 0, 0])
    with pytest.raises(DetectorError, match='backwards'):
        det.update(0.0, [0, 0])
    with pytest.raises(DetectorError, match='confirm_samples must be an integer >= 1'):
        DetectorParameters(confirm_samples=0)
    with pytest.raises(DetectorError, match='k_sigma must be finite and > 0'):
        DetectorParameters(k_sigma=float('nan'))
    with pytest.raises(DetectorError, match='names'):
        Detector([1.0, 1.0], channel_names=['a'])


def test_event_as_dict():
    det = Detector.from_noise([1.0], DetectorParameters(confirm_samples=1), channel_names=['g'])
    (event,) = det.update(0.5, [-7.0])
    assert event.as_dict() == dict(t_s=0.5, channel=0, channel_name='g', kind='alarm',
                                   residual=-7.0, threshold=4.0, onset_s=0.5)


# ---------------------------------------------------------------------- the mu rule
def test_mu_rule_calibrates_in_its_window_arms_and_latches():
    det = Detector.calibrated(CalibratedThreshold(calibration_window_s=0.5), 1, 1.0)
    for t, r in ((0.5, 1.0), (1.0, 1e-15), (1.2, 2e-15)):      # before/inside calibration
        assert det.update(t, [r]) == [] and not det.armed(t)
    assert det.update(1.5, [1e-11]) == [] and det.armed(1.5)    # mu = max(1e3 * 2e-15, 1e-10)
    assert det.thresholds[0] == pytest.approx(1e-10) and det.floor[0] == 2e-15
    assert [e.kind for e in det.update(1.6, [1e-9])] == ['alarm']
    assert det.update(1.7, [0.0]) == [] and det.latched[0]      # never clears
    assert det.alarm_time_s[0] == pytest.approx(1.6)
    det = Detector.calibrated(CalibratedThreshold(calibration_window_s=0.5), 1, 1.0)
    det.update(1.0, [1e-6])
    det.update(1.5, [0.0])
    assert det.thresholds[0] == pytest.approx(1e-3)             # factor 1e3 above the floor


def test_mu_rule_fixed_mu_waits_for_the_window_and_batches_members_as_channels():
    fixed = Detector.calibrated(CalibratedThreshold(mu=0.1), 3, 0.0)
    fixed.update(0.4, [0.2, 0.2, 0.0])                          # not armed yet (window 0.5 s)
    assert not fixed.latched.any()
    fixed.update(0.6, [0.2, 0.05, 0.0])
    assert fixed.latched.tolist() == [True, False, False] and fixed.thresholds.tolist() == [0.1] * 3


def test_mu_rule_parameters_are_checked():
    with pytest.raises(DetectorError, match='mu_factor must be finite and >= 1'):
        CalibratedThreshold(mu_factor=0.5)
    with pytest.raises(DetectorError, match='mu must be finite and > 0'):
        CalibratedThreshold(mu=0.0)


def test_mu_rule_window_and_start_are_checked():
    with pytest.raises(DetectorError, match='mu_min must be finite and > 0, got 0.0'):
        CalibratedThreshold(mu_min=0.0)
    with pytest.raises(DetectorError, match='calibration start must be >= 0 s, got -1.0'):
        CalibratedThreshold(calibration_start_s=-1.0)
    for window in (0.0, -0.5, math.inf):
        with pytest.raises(DetectorError, match='calibration window must be > 0 s'):
            CalibratedThreshold(calibration_window_s=window)
    det = Detector.calibrated(CalibratedThreshold(calibration_start_s=2.0), 1, 0.0)
    assert det.calibration_start_s == 2.0 and det.armed_from_s == pytest.approx(2.5)


def test_mu_rule_alarm_latches_through_any_quiet_time():
    det = Detector.calibrated(CalibratedThreshold(mu=0.1, calibration_window_s=0.5), 1, 0.0)
    assert [e.kind for e in det.update(1.0, [1.0])] == ['alarm']
    events = [e for k in range(1, 2001) for e in det.update(1.0 + 0.5 * k, [0.0])]
    assert events == []                                         # 1000 s quiet: still no 'cleared'
    assert [e.kind for e in det.update(1002.0, [1.0])] == []    # and no second alarm either


@pytest.mark.parametrize('kwargs, message', [
    (dict(k_sigma=-1.0), 'k_sigma must be finite and > 0'),
    (dict(k_sigma=0.0), 'k_sigma must be finite and > 0'),
    (dict(confirm_samples=1.5), 'confirm_samples must be an integer >= 1, got 1.5'),
    (dict(confirm_samples=True), 'confirm_samples must be an integer >= 1, got True'),
    (dict(clear_hold_s=-1.0), r'clear_hold_s must be >= 0 s \(inf: never clear\), got -1.0'),
    (dict(clear_hold_s=float('nan')), r'clear_hold_s must be >= 0 s'),
])
def test_bad_detector_parameters_are_refused(kwargs, message):
    with pytest.raises(DetectorError, match=message):
        DetectorParameters(**kwargs)


def test_edge_values_of_the_detector_parameters_are_accepted():
    p = DetectorParameters(k_sigma=0.5, confirm_samples=3, clear_hold_s=0.0)
    det = Detector.from_noise([1.0], p)
    assert det.thresholds.tolist() == [0.5]
    DetectorParameters(clear_hold_s=0.5)
    # clear_hold_s = 0: the alarm clears on the first quiet sample
    assert [e.kind for e in feed(det, [[1.0]] * 3 + [[0.0]])] == ['alarm', 'cleared']


def test_bad_sigma_floor_and_thresholds_are_refused_naming_the_channel():
    with pytest.raises(DetectorError, match=r'sigma must be a vector of finite values >= 0, got \[1.0, -0.5\]'):
        thresholds_from_noise([1.0, -0.5])
    with pytest.raises(DetectorError, match='sigma must be a vector'):
        thresholds_from_noise([[1.0, 2.0], [3.0, 4.0]])
    with pytest.raises(DetectorError, match=r'^a threshold is zero: .* channel\(s\) \[1\]$'):
        thresholds_from_noise([0.2, 0.0])
    with pytest.raises(DetectorError, match=r'floor must be finite and >= 0'):
        thresholds_from_noise([1.0], floor=float('nan'))
    for bad in ([1.0, 0.0], [1.0, -1.0], [1.0, float('nan')], [[1.0, 2.0]]):
        with pytest.raises(DetectorError, match='thresholds must be a vector of finite values > 0'):
            Detector(bad)
    det = Detector([1.0, 2.0])
    assert not det.thresholds.flags.writeable           # a detector's thresholds are fixed


def test_robust_sigma_and_confirmed_residual_validate_their_shape_and_centre_each_channel():
    """The MAD is taken about each channel's own median: offsets of 0 and 10 change nothing."""
    rng = np.random.default_rng(3)
    r = rng.standard_normal((4000, 2)) * [0.5, 2.0] + [0.0, 10.0]
    np.testing.assert_allclose(robust_sigma(r), [0.5, 2.0], rtol=0.05)
    np.testing.assert_allclose(robust_sigma(np.zeros((2, 3))), [0.0, 0.0, 0.0])
    with pytest.raises(DetectorError, match=r'n_samples >= 2, N\), got \(1, 3\)'):
        robust_sigma(np.zeros((1, 3)))
    with pytest.raises(DetectorError, match=r'residuals must have shape \(n_samples, N\), got \(4,\)'):
        confirmed_residual(np.zeros(4))


def test_false_alarm_rate_defaults_are_ten_minutes_on_six_channels():
    p = math.erfc(4 / math.sqrt(2))
    assert false_alarm_rate() == pytest.approx(6000 * 6 * p**2, rel=1e-12)


def test_update_names_a_bad_time_or_the_infinite_channel():
    det = Detector.from_noise([1.0, 1.0])
    with pytest.raises(DetectorError, match='sample time must be finite, got nan'):
        det.update(float('nan'), [0, 0])
    with pytest.raises(DetectorError, match=r'infinite entry on channel\(s\) \[1\]'):
        det.update(0.0, [0, float('-inf')])
    det.update(1.0, [0, 0])
    assert det.update(1.0, [0, 0]) == []                  # the same time again is allowed


def test_integer_input_gives_float_thresholds_and_statistics():
    assert Detector([4, 5]).thresholds.dtype == np.float64
    c = confirmed_residual([[1, -2], [3, 4]])
    assert c.dtype == np.float64 and c.tolist() == [[1.0, 2.0], [1.0, 2.0]]
