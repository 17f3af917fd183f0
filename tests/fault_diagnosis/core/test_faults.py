"""Sensor fault models and schedules (spacecraft_nodes.fault_diagnosis.core.faults)."""
import math

import numpy as np
import pytest

from spacecraft_nodes.fault_diagnosis.core.faults import (FAULT_KINDS, Fault, FaultError, FaultSchedule,
                                          parse_fault)
from spacecraft_nodes.core.sensors import sensor_suite

SIX = sensor_suite('six')
TS = 0.1
DEG = math.pi / 180


def run(schedule, times, y_clean=None, seed=0):
    rng = np.random.default_rng(seed)
    y_clean = np.zeros((len(times), schedule.n_channels)) if y_clean is None else y_clean
    out = [schedule.apply(t, y, rng) for t, y in zip(times, y_clean)]
    return (np.array([o.y for o in out]), np.array([o.active for o in out]),
            np.array([o.a for o in out]))


def test_bias_is_a_step_on_its_channel_from_start_to_end_exclusive():
    fault = Fault.from_degrees('bias', 'gyro_q', 40.0, 0.3, suite=SIX, end_s=50.0)
    assert fault.channel == 1 and fault.magnitude == pytest.approx(0.3 * DEG)
    times = np.arange(600) * TS
    y, active, a = run(FaultSchedule((fault,), 6), times)
    on = (times >= 40.0 - 1e-9) & (times < 50.0 - 1e-9)
    assert active[:, 1].tolist() == on.tolist()
    assert np.flatnonzero(on)[[0, -1]].tolist() == [400, 499]  # 40.0 s computed as 400 * 0.1
    np.testing.assert_allclose(a[on, 1], 0.3 * DEG)
    assert not a[~on].any() and not np.delete(a, 1, axis=1).any()
    np.testing.assert_array_equal(y, a)  # y = y_clean + a with y_clean = 0


def test_injected_value_is_y_faulty_minus_y_clean():
    schedule = FaultSchedule.from_specs([
        dict(kind='bias', channel=2, start_s=1.0, magnitude_deg=0.5),
        dict(kind='noise', channel='angle_psi', start_s=0.0, magnitude_deg=0.1)], SIX)
    rng = np.random.default_rng(3)
    y_clean = rng.standard_normal((50, 6))
    y, _, a = run(schedule, np.arange(50) * TS, y_clean)
    np.testing.assert_allclose(y - y_clean, a, atol=1e-15)


def test_drift_is_a_ramp_from_start():
    fault = parse_fault(dict(kind='drift', channel='angle_theta', start_s=2.0,
                             magnitude_deg=0.01), SIX)
    times = np.arange(100) * TS
    _, active, a = run(FaultSchedule((fault,), 6), times)
    expected = np.where(active[:, 4], 0.01 * DEG * (times - 2.0), 0.0)
    np.testing.assert_allclose(a[:, 4], expected, atol=1e-15)
    assert a[-1, 4] == pytest.approx(0.01 * DEG * 7.9)


def test_stuck_at_holds_the_value_at_onset_and_releases_at_end():
    fault = Fault.from_degrees('stuck', 4, 1.0, suite=SIX, end_s=2.0)  # sensor 4 = angle_phi
    assert fault.channel_name == 'angle_phi'
    times = np.arange(40) * TS
    y_clean = np.tile(times[:, None], (1, 6))  # every channel ramps with time
    schedule = FaultSchedule((fault,), 6)
    y, active, a = run(schedule, times, y_clean)
    on = active[:, 3]
    np.testing.assert_allclose(y[on, 3], 1.0)  # the value of the first active tick
    np.testing.assert_allclose(y[~on, 3], y_clean[~on, 3])
    np.testing.assert_allclose(a[on, 3], 1.0 - times[on])
    # a new run (reset) latches again at its own onset value
    schedule.reset()
    y2, _, _ = run(schedule, times, y_clean + 5.0)
    np.testing.assert_allclose(y2[on, 3], 6.0)


def test_noise_increase_is_deterministic_zero_mean_with_the_given_std():
    spec = [dict(kind='noise', channel='gyro_p', start_s=0.0, magnitude_deg=0.2)]
    times = np.arange(5000) * TS
    _, _, a1 = run(FaultSchedule.from_specs(spec, SIX), times, seed=7)
    _, _, a2 = run(FaultSchedule.from_specs(spec, SIX), times, seed=7)
    np.testing.assert_array_equal(a1, a2)
    assert np.std(a1[:, 0]) == pytest.approx(0.2 * DEG, rel=0.04)  # 4 sigma of the estimate
    assert abs(np.mean(a1[:, 0])) < 0.06 * 0.2 * DEG


def test_random_stream_consumption_does_not_depend_on_activity():
    early = FaultSchedule.from_specs([dict(kind='noise', channel=1, start_s=0.0, magnitude=1.0)], SIX)
    late = FaultSchedule.from_specs([dict(kind='noise', channel=1, start_s=5.0, magnitude=1.0)], SIX)
    times = np.arange(100) * TS
    _, act_early, a_early = run(early, times, seed=1)
    _, act_late, a_late = run(late, times, seed=1)
    both = act_early[:, 1] & act_late[:, 1]
    np.testing.assert_array_equal(a_early[both], a_late[both])


def test_intermittent_bias_follows_period_and_duty_cycle():
    fault = Fault.from_degrees('intermittent', 'gyro_r', 10.0, 0.4, suite=SIX, end_s=30.0,
                               period_s=4.0, duty_cycle=0.25)
    times = np.arange(400) * TS
    _, active, a = run(FaultSchedule((fault,), 6), times)
    phase = np.round((times - 10.0) % 4.0, 9)
    expected = (times >= 10.0 - 1e-9) & (times < 30.0 - 1e-9) & (phase < 1.0)
    assert active[:, 2].tolist() == expected.tolist()
    np.testing.assert_allclose(a[expected, 2], 0.4 * DEG)
    assert expected[100:110].all() and not expected[110:140].any()  # 1 s on, 3 s off
    assert active[:, 2].sum() == 5 * 10


def test_several_faults_at_once_and_composition_on_one_channel():
    schedule = FaultSchedule.from_specs([
        dict(kind='bias', channel='gyro_r', start_s=1.0, magnitude_deg=0.3),
        dict(kind='bias', channel='angle_theta', start_s=1.0, magnitude_deg=0.5),
        dict(kind='drift', channel='angle_theta', start_s=2.0, magnitude_deg=0.1),
        dict(kind='stuck', channel='angle_theta', start_s=3.0)], SIX)
    assert schedule.faulty_channels == (2, 4)
    times = np.arange(50) * TS
    y, active, a = run(schedule, times)
    assert active[10:, [2, 4]].all() and not active[:, [0, 1, 3, 5]].any()
    np.testing.assert_allclose(a[25, 4], (0.5 + 0.1 * 0.5) * DEG)
    # the stuck-at holds what the two faults before it produced at 3 s
    np.testing.assert_allclose(y[30:, 4], (0.5 + 0.1 * 1.0) * DEG)


def test_any_channel_of_the_nine_suite():
    nine = sensor_suite('nine')
    fault = parse_fault(dict(kind='bias', sensor=8, start_s=0.0, magnitude_deg=1.0), nine)
    assert fault.channel == 7 and fault.channel_name == 'sum_theta_psi'
    _, active, a = run(FaultSchedule((fault,), 9), [0.0])
    assert active[0].tolist() == [False] * 7 + [True, False]
    assert a[0, 7] == pytest.approx(DEG)


def test_aliases_and_kinds():
    assert set(FAULT_KINDS) == {'bias', 'drift', 'stuck', 'noise', 'intermittent'}
    assert Fault('step', 0, 0.0, magnitude=1.0).kind == 'bias'
    assert Fault('ramp', 0, 0.0, magnitude=1.0).kind == 'drift'
    assert Fault('stuck_at', 0, 0.0).kind == 'stuck'


@pytest.mark.parametrize('channel', ['gyro_x', 0, 7, 'GYRO_Q'])
def test_bad_channel_is_a_key_error(channel):
    with pytest.raises(KeyError, match='sensor|channel'):
        parse_fault(dict(kind='bias', channel=channel, start_s=0.0, magnitude_deg=1.0), SIX)


@pytest.mark.parametrize('field, value, message', [
    ('magnitude_deg', float('nan'), 'finite'),
    ('magnitude_deg', float('inf'), 'finite'),
    ('start_s', float('nan'), 'finite'),
    ('start_s', -1.0, '>= 0'),
    ('end_s', 0.5, 'later than start_s'),
    ('end_s', float('inf'), 'finite'),
    ('kind', 'spike', 'unknown fault kind'),
    ('magnitude_deg', 'big', 'number'),
])
def test_invalid_specs_are_rejected_with_a_clear_message(field, value, message):
    spec = dict(kind='bias', channel='gyro_p', start_s=1.0, magnitude_deg=0.1)
    spec[field] = value
    with pytest.raises(FaultError, match=message):
        parse_fault(spec, SIX)


@pytest.mark.parametrize('spec, message', [
    (dict(kind='intermittent', channel=1, start_s=0, magnitude_deg=1, duty_cycle=0.5), 'period_s'),
    (dict(kind='intermittent', channel=1, start_s=0, magnitude_deg=1, period_s=1, duty_cycle=1.5),
     'duty_cycle'),
    (dict(kind='intermittent', channel=1, start_s=0, magnitude_deg=1, period_s=0, duty_cycle=0.5),
     'period_s > 0'),
    (dict(kind='bias', channel=1, start_s=0, magnitude_deg=1, period_s=2.0), 'only to intermittent'),
    (dict(kind='noise', channel=1, start_s=0, magnitude_deg=-1), 'standard deviation'),
    (dict(kind='bias', channel=1, start_s=0), 'no magnitude'),
    (dict(kind='bias', channel=1, start_s=0, magnitude=1, magnitude_deg=1), 'not both'),
    (dict(kind='bias', channel=1, magnitude_deg=1), 'start_s'),
    (dict(kind='bias', start_s=0, magnitude_deg=1), 'no channel'),
    (dict(channel=1, start_s=0, magnitude_deg=1), 'no kind'),
    (dict(kind='bias', channel=1, start_s=0, magnitude_deg=1, colour='red'), 'unknown fault field'),
])
def test_inconsistent_specs(spec, message):
    with pytest.raises(FaultError, match=message):
        parse_fault(spec, SIX)


def test_apply_checks_its_inputs():
    schedule = FaultSchedule.from_specs([dict(kind='bias', channel=1, start_s=0, magnitude=1.0)], SIX)
    with pytest.raises(FaultError, match='shape'):
        schedule.apply(0.0, np.zeros(5), np.random.default_rng())
    with pytest.raises(FaultError, match='Generator'):
        schedule.apply(0.0, np.zeros(6), np.random.RandomState(0))
    with pytest.raises(FaultError, match='finite'):
        schedule.apply(float('nan'), np.zeros(6), np.random.default_rng())
    with pytest.raises(FaultError, match='outside'):
        FaultSchedule((Fault('bias', 6, 0.0, magnitude=1.0),), 6)
