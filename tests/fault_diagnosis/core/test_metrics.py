"""Scoring a run against the injected faults (spacecraft_nodes.fault_diagnosis.core.metrics)."""
import math

import numpy as np
import pytest

from spacecraft_nodes.core.detector import DetectorEvent
from spacecraft_nodes.errors import ModelError
from spacecraft_nodes.fault_diagnosis.core.metrics import FaultMetricsError, degree_unit, score_faults
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.fault_diagnosis.core.uio import channel_noise_sigma

DEG = math.pi / 180
SIGMA = channel_noise_sigma(sensor_suite('six'))
T = np.arange(1200) * 0.1


def bias_run(channel=1, magnitude=0.3 * DEG, onset=400, end=None, seed=0, lag=0):
    """a_true: a bias from sample `onset`; a_hat = a_true (delayed by `lag`) + sensor noise."""
    rng = np.random.default_rng(seed)
    a = np.zeros((T.size, 6))
    a[onset:end, channel] = magnitude
    a_hat = np.roll(a, lag, axis=0) + rng.standard_normal(a.shape) * SIGMA
    return a, a_hat


def alarm(t, channel, kind='alarm'):
    return DetectorEvent(t_s=t, channel=channel, channel_name='', kind=kind, residual=0.0,
                         threshold=1.0, onset_s=t)


def test_a_clean_detection_is_scored_in_degree_units():
    a, a_hat = bias_run()
    score = score_faults(T, a, a_hat, [alarm(40.1, 1)], noise_sigma=SIGMA)
    s = score['gyro_q']
    assert (s.onset_s, s.end_s) == (40.0, pytest.approx(119.9))
    assert s.detection_delay_s == pytest.approx(0.1) and s.detected and s.isolated
    assert s.reconstruction_delay_samples == 0
    assert s.unit == 'deg/s'
    assert s.reconstruction_rmse == pytest.approx(0.05, rel=0.06)  # the noise floor, deg/s
    assert score.false_alarms == 0
    d = score.as_dict()
    assert d['channels']['gyro_q']['reconstruction_rmse'] == s.reconstruction_rmse
    assert d['false_alarms'] == 0 and d['channels']['gyro_q']['detected']


def test_reconstruction_delay_counts_samples_to_lock():
    a, a_hat = bias_run(lag=3)
    s = score_faults(T, a, a_hat, [alarm(40.2, 1)], noise_sigma=SIGMA)['gyro_q']
    assert s.reconstruction_delay_samples == 3
    assert s.reconstruction_rmse == pytest.approx(0.05, rel=0.06)  # from the lock on


def test_an_alarm_on_a_healthy_channel_is_a_false_alarm_and_breaks_isolation():
    a, a_hat = bias_run()
    events = [alarm(40.1, 1), alarm(60.0, 4), alarm(10.0, 0), alarm(70.0, 4, 'cleared')]
    score = score_faults(T, a, a_hat, events, noise_sigma=SIGMA)
    assert score.false_alarms == 2
    assert [e['channel_name'] for e in score.false_alarm_events] == ['angle_theta', 'gyro_p']
    assert not score['gyro_q'].isolated and score['gyro_q'].detected


def test_missed_fault_and_an_alarm_before_onset():
    a, a_hat = bias_run()
    score = score_faults(T, a, a_hat, [alarm(30.0, 1)], noise_sigma=SIGMA)
    assert score['gyro_q'].detection_delay_s is None and not score['gyro_q'].isolated
    assert score.false_alarms == 1


def test_an_alarm_shortly_after_the_fault_ends_is_not_false():
    a, a_hat = bias_run(end=500)
    score = score_faults(T, a, a_hat, [alarm(50.5, 1)], noise_sigma=SIGMA)
    assert score.false_alarms == 0 and score['gyro_q'].detection_delay_s == pytest.approx(10.5)


def test_two_faults_and_mapping_events_with_names():
    a1, h1 = bias_run(channel=2)
    a2, h2 = bias_run(channel=4, magnitude=0.5 * DEG, seed=1)
    a, a_hat = a1 + a2, np.where(a2 != 0, h2, h1)
    events = [dict(t_s=40.1, channel='gyro_r', kind='alarm'), dict(t_s=40.1, channel=4, kind='alarm')]
    score = score_faults(T, a, a_hat, events, noise_sigma=SIGMA)
    assert [s.channel_name for s in score.channels] == ['gyro_r', 'angle_theta']
    assert score['angle_theta'].unit == 'deg'
    assert score['angle_theta'].reconstruction_rmse == pytest.approx(0.01, rel=0.08)
    assert all(s.isolated for s in score.channels) and score.false_alarms == 0
    with pytest.raises(KeyError, match='no fault'):
        score['gyro_p']


def test_a_reconstruction_that_never_locks():
    a, _ = bias_run()
    never = np.zeros_like(a)
    s = score_faults(T, a, never, [alarm(40.1, 1)], noise_sigma=SIGMA)['gyro_q']
    assert s.reconstruction_delay_samples is None
    assert s.reconstruction_rmse == pytest.approx(0.3)


def test_default_tolerance_without_noise_is_a_fraction_of_the_fault():
    a, _ = bias_run()
    a_hat = a * 1.05
    s = score_faults(T, a, a_hat, [])['gyro_q']
    assert s.reconstruction_delay_samples == 0 and not s.detected
    assert score_faults(T, a, a * 1.2, [])['gyro_q'].reconstruction_delay_samples is None


def test_intermittent_fault_window_and_explicit_active_mask():
    a = np.zeros((T.size, 6))
    on = (T >= 40) & (((T - 40) % 4) < 1)
    a[on, 5] = 0.2 * DEG
    active = a != 0
    s = score_faults(T, a, a.copy(), [alarm(40.1, 5)], active=active)['angle_psi']
    assert s.onset_s == 40.0 and s.end_s == pytest.approx(T[on][-1])
    assert s.reconstruction_rmse == 0.0 and s.isolated


def test_inconsistent_inputs():
    a, a_hat = bias_run()
    with pytest.raises(FaultMetricsError, match='disagree'):
        score_faults(T[:-1], a, a_hat, [])
    with pytest.raises(FaultMetricsError, match='increasing'):
        score_faults(T[::-1], a, a_hat, [])
    with pytest.raises(FaultMetricsError, match='channel_names'):
        score_faults(T, a[:, :5], a_hat[:, :5], [])
    with pytest.raises(FaultMetricsError, match='unknown channel'):
        score_faults(T, a, a_hat, [dict(t_s=1.0, channel='gyro_x', kind='alarm')])
    with pytest.raises(FaultMetricsError, match='t_s, channel and kind'):
        score_faults(T, a, a_hat, [dict(t_s=1.0)])
    assert degree_unit('rad/s') == 'deg/s' and degree_unit('rad') == 'deg'
    with pytest.raises(ModelError, match="no degree-based unit for 'm'"):
        degree_unit('m')
