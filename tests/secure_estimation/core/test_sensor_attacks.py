"""Additive sensor-channel attacks: shapes of a(t), units, replay, errors."""
import math

import numpy as np
import pytest

from spacecraft_nodes.secure_estimation.core.sensor_attacks import (
    BiasAttack, RampAttack, SensorAttackError, SensorAttackSchedule, SinusoidAttack, bias_deg,
    bias_deg_s, ramp_deg_per_s, ramp_deg_s_per_s, replay, sensor_attack_from_dict, sinusoid_deg,
    sinusoid_deg_s)
from spacecraft_nodes.core.sensors import sensor_suite

SIX = sensor_suite('six')
TS = 0.1


def run(schedule, y_of_t, t_end_s):
    """Apply the schedule at t = k Ts; returns times, attacked outputs and true attacks."""
    ts = np.arange(int(round(t_end_s / TS))) * TS
    out = [schedule.apply(t, y_of_t(t)) for t in ts]
    return ts, np.array([o[0] for o in out]), np.array([o[1] for o in out])


def test_bias_window_and_a_true():
    sched = SensorAttackSchedule([bias_deg('angle_phi', magnitude_deg=2.0, start_s=1.0,
                                           end_s=2.0)], SIX)
    ts, y, a = run(sched, lambda t: np.full(6, 0.5), 3.0)
    on = (ts >= 1.0 - 1e-12) & (ts < 2.0 - 1e-12)
    np.testing.assert_allclose(a[on, 3], math.radians(2.0))
    assert np.all(a[~on] == 0) and np.all(np.delete(a, 3, axis=1) == 0)
    np.testing.assert_allclose(y - 0.5, a)


def test_ramp_and_sinusoid_values():
    ramp = ramp_deg_s_per_s('gyro_q', slope_deg_s_per_s=0.5, start_s=2.0)
    sine = sinusoid_deg(6, amplitude_deg=3.0, frequency_hz=0.25, start_s=1.0)
    sched = SensorAttackSchedule([ramp, sine], SIX)
    _, a = sched.apply(6.0, np.zeros(6))
    assert a[1] == pytest.approx(math.radians(0.5) * 4.0)
    assert a[5] == pytest.approx(math.radians(3.0) * math.sin(2 * math.pi * 0.25 * 5.0))
    assert sched.attacked_sensors == (2, 6)
    assert sched.active_sensors(1.5) == (6,) and sched.active_sensors(0.5) == ()


def test_degree_helpers_convert_to_si():
    assert bias_deg_s(1, magnitude_deg_s=10.0, start_s=0).magnitude == (math.radians(10.0),)
    assert ramp_deg_per_s(4, slope_deg_per_s=1.0, start_s=0).magnitude == (math.radians(1.0),)
    s = sinusoid_deg_s(2, amplitude_deg_s=1.0, frequency_hz=1.0, start_s=0, phase_deg=90.0)
    assert s.phase_rad == pytest.approx(math.pi / 2) and s.channel_unit == 'rad/s'
    multi = BiasAttack(channels=('gyro_p', 'gyro_r'), start_s=0, magnitude=(0.1, -0.2))
    _, a = SensorAttackSchedule([multi], SIX).apply(0.0, np.zeros(6))
    np.testing.assert_allclose(a, [0.1, 0, -0.2, 0, 0, 0])


def test_replay_records_then_plays_back_looping():
    rec = replay('angle_theta', record_start_s=1.0, record_end_s=2.0, start_s=5.0, end_s=8.0)
    sched = SensorAttackSchedule([rec], SIX)
    signal = lambda t: np.full(6, t)                        # noqa: E731  channel value = time
    ts, y, a = run(sched, signal, 9.0)
    for t, yk in zip(ts, y):
        if 5.0 - 1e-9 <= t < 8.0 - 1e-9:
            expected = (10 + round((t - 5.0) / TS) % 10) * TS   # recording of [1, 2) s, looped
            assert yk[4] == pytest.approx(expected, abs=1e-9)
        else:
            assert yk[4] == pytest.approx(t)
    assert np.all(np.delete(a, 4, axis=1) == 0)
    # deterministic: a reset schedule replays exactly the same values
    sched.reset()
    _, y2, _ = run(sched, signal, 9.0)
    np.testing.assert_array_equal(y, y2)


def test_replay_without_recording_is_explained():
    rec = replay(5, record_start_s=1.0, record_end_s=2.0, start_s=3.0)
    sched = SensorAttackSchedule([rec], SIX)
    with pytest.raises(SensorAttackError, match='recorded nothing'):
        sched.apply(3.0, np.zeros(6))
    with pytest.raises(SensorAttackError, match='recorded before it is played'):
        replay(5, record_start_s=1.0, record_end_s=4.0, start_s=3.0)


@pytest.mark.parametrize('channel, message', [
    ('gyro_x', "unknown sensor channel 'gyro_x'"), (7, 'outside 1..6'), (0, 'outside 1..6')])
def test_unknown_channels(channel, message):
    with pytest.raises(SensorAttackError, match=message):
        SensorAttackSchedule([BiasAttack(channels=(channel,), start_s=0, magnitude=1.0)], SIX)


def test_unit_mismatch_names_the_right_helper():
    with pytest.raises(SensorAttackError, match='measures rad/s; use the helper .*bias_deg_s'):
        SensorAttackSchedule([bias_deg('gyro_p', magnitude_deg=1.0, start_s=0)], SIX)
    with pytest.raises(SensorAttackError, match='measures rad; .*bias_deg\\)'):
        SensorAttackSchedule([bias_deg_s(4, magnitude_deg_s=1.0, start_s=0)], SIX)


@pytest.mark.parametrize('kwargs, message', [
    (dict(magnitude=float('nan')), 'magnitude must be a finite number'),
    (dict(magnitude=float('inf')), 'magnitude must be a finite number'),
    (dict(magnitude=1.0, start_s=float('nan')), 'start_s must be a finite number'),
    (dict(magnitude=1.0, start_s=3.0, end_s=2.0), 'end_s .* must be later than start_s'),
    (dict(magnitude=(1.0, 2.0)), '2 values for 1 channels'),
])
def test_bad_numbers_are_rejected(kwargs, message):
    args = dict(channels=(1,), start_s=0.0) | kwargs
    with pytest.raises(SensorAttackError, match=message):
        BiasAttack(**args)


def test_bad_measurements_are_rejected():
    sched = SensorAttackSchedule([], SIX)
    with pytest.raises(SensorAttackError, match='6 channel values'):
        sched.apply(0.0, np.zeros(5))
    with pytest.raises(SensorAttackError, match="NaN or Inf on channels \\['angle_psi'\\]"):
        sched.apply(0.0, np.r_[np.zeros(5), np.inf])
    with pytest.raises(SensorAttackError, match='t_s must be a finite number'):
        sched.apply(float('nan'), np.zeros(6))


def test_from_dict_matches_helpers_and_rejects_typos():
    spec = {'kind': 'bias', 'channels': 'angle_phi', 'start_s': 40, 'magnitude_deg': 5.0}
    assert sensor_attack_from_dict(spec) == bias_deg('angle_phi', magnitude_deg=5.0, start_s=40)
    ramp = sensor_attack_from_dict({'kind': 'ramp', 'channels': [1], 'start_s': 1, 'end_s': None,
                                    'magnitude_deg_s_per_s': 0.1})
    assert isinstance(ramp, RampAttack) and math.isinf(ramp.end_s)
    sine = sensor_attack_from_dict({'kind': 'sinusoid', 'channels': [2], 'start_s': 0,
                                    'magnitude_deg_s': 1, 'frequency_hz': 0.5, 'phase_deg': 30})
    assert isinstance(sine, SinusoidAttack) and sine.phase_rad == pytest.approx(math.pi / 6)
    with pytest.raises(SensorAttackError, match='unknown attack kind'):
        sensor_attack_from_dict({'kind': 'spoof', 'channels': [1], 'start_s': 0})
    with pytest.raises(SensorAttackError, match='exactly one of'):
        sensor_attack_from_dict({'kind': 'bias', 'channels': [1], 'start_s': 0})
    with pytest.raises(SensorAttackError, match='unexpected keys .*magnitud_deg'):
        sensor_attack_from_dict({'kind': 'bias', 'channels': [1], 'start_s': 0,
                                 'magnitude': 1.0, 'magnitud_deg': 2.0})
