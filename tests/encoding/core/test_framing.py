"""Framed link (several link samples per radio frame): the encoding layer's results do not move.

A frame of ``F`` samples delays every command by ``D = F - 1`` link periods; the observer and the
attacker model that latency (:mod:`spacecraft_nodes.encoding.core.continuous_loop`), so the
claims of the layer -- sync, zero cost, stealth without encoding, detection at the injection --
hold at the same sample times and sizes.  Tolerances: alarm time and detection delay within half
a link period, residual jump within 0.1 decade, sync error within 1e-9 relative (the circuits do
not see the plant), attitude within 1e-3 relative (a 9 ms latency in a 0.1 rad/s loop).
"""
from dataclasses import replace

import numpy as np
import pytest

from spacecraft_nodes.core.detector import CalibratedThreshold
from spacecraft_nodes.core.link import DEFAULT_FRAME_SAMPLES, actuation_latency_samples
from spacecraft_nodes.encoding.core.continuous_loop import (ContinuousLoopConfig, LoopConfigError,
                                                            ObserverPD, simulate_batch)
from spacecraft_nodes.encoding.core.metrics import (detection_delay_s, relative_trajectory_difference,
                                                    residual_jump_decades, sync_error_at)
from spacecraft_nodes.encoding.core.stealthy_attack import StealthyAttackParameters

T_ATTACK = 1.8
FRAMED = 10
HALF_PERIOD_S = 0.5e-3


def _runs(frame_samples: int) -> dict:
    base = ContinuousLoopConfig(duration_s=2.2, encoding_start_s=1.5, frame_samples=frame_samples,
                                detector=CalibratedThreshold(calibration_window_s=0.2))
    pitch = StealthyAttackParameters(start_time_s=T_ATTACK)
    members = {'on': base, 'off': replace(base, encoding_enabled=False),
               'on_pitch': replace(base, attack=pitch),
               'off_pitch': replace(base, encoding_enabled=False, attack=pitch),
               'on_roll': replace(base, attack=replace(pitch, target_axis='roll'))}
    result = simulate_batch(list(members.values()))
    return {name: result.member(i) for i, name in enumerate(members)}


@pytest.fixture(scope='module')
def runs():
    return {1: _runs(1), FRAMED: _runs(FRAMED)}


def test_latency_is_one_frame_less_one_sample():
    assert DEFAULT_FRAME_SAMPLES == 1 and actuation_latency_samples(1) == 0
    assert actuation_latency_samples(FRAMED) == FRAMED - 1
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match='frame_samples'):
            actuation_latency_samples(bad)
    with pytest.raises(LoopConfigError, match='frame_samples'):
        ContinuousLoopConfig(frame_samples=0)


def test_detection_time_delay_and_jump_unchanged(runs):
    for name in ('on_pitch', 'on_roll'):
        one, framed = runs[1][name], runs[FRAMED][name]
        assert abs(float(framed.alarm_time_s) - float(one.alarm_time_s)) < HALF_PERIOD_S
        d1 = detection_delay_s(one.t, one.alarm, T_ATTACK)
        dF = detection_delay_s(framed.t, framed.alarm, T_ATTACK)
        assert d1 == pytest.approx(1e-3, abs=HALF_PERIOD_S)      # one link period
        assert abs(dF - d1) < HALF_PERIOD_S
        j1, jF = (residual_jump_decades(r.t, r.residual, T_ATTACK, pre_window_s=0.1,
                                        post_window_s=0.4, y=r.y) for r in (one, framed))
        assert j1 > 10 and abs(jF - j1) < 0.1


def test_sync_unchanged(runs):
    one, framed = runs[1]['on'], runs[FRAMED]['on']
    for t in (0.3, 1.0):
        e1 = sync_error_at(one.t, one.xi, one.xi_hat, t)
        eF = sync_error_at(framed.t, framed.xi, framed.xi_hat, t)
        assert eF == pytest.approx(e1, rel=1e-9)


def test_observer_stays_exact_and_the_classical_attack_stealthy(runs):
    r = runs[FRAMED]
    mu = float(r['on'].mu)
    assert r['on'].residual.max() < 1e-12                       # x_hat = x, latency modelled
    assert relative_trajectory_difference(r['on'].x, r['off'].x) < 1e-12   # zero cost
    assert r['off_pitch'].residual.max() < 1e-3 * mu and not r['off_pitch'].alarm.any()
    drift_1 = runs[1]['off_pitch'].x[-1, 4] - runs[1]['off'].x[-1, 4]
    drift_F = r['off_pitch'].x[-1, 4] - r['off'].x[-1, 4]
    assert drift_F == pytest.approx(drift_1, rel=1e-3)          # the attack drives pitch the same


def test_attitude_differs_only_by_the_latency(runs):
    diff = relative_trajectory_difference(runs[FRAMED]['on'].x, runs[1]['on'].x)
    assert 0 < diff < 1e-3


def test_observer_holds_the_command_of_d_periods_ago():
    A = np.zeros((1, 1))
    B = np.ones((1, 1))
    C = np.ones((1, 1))
    obs = ObserverPD(A, B, C, K=-np.ones((1, 1)), L=np.zeros((1, 1)), x_hat0=[1.0],
                     n_substeps=1, latency_samples=2)
    applied = []
    for _ in range(4):
        obs.sample([obs.x_hat[0]])           # u_n = x_hat_n
        applied.append(float(obs.applied_input()[0]))
        obs.advance(0.0, 1.0)
    assert applied == [0.0, 0.0, 1.0, 1.0]  # u_0 = 1 acts from period 2; x_hat grows from 3
    obs.advance(0.0, 1.0)                    # a lost sample: the plant holds what it had
    assert float(obs.applied_input()[0]) == pytest.approx(1.0)
