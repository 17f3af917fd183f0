"""The demo pages' model, without ROS: decimation, the decoder's verdict, the controls."""
from __future__ import annotations

import json

import pytest

from spacecraft_nodes.live.demo import DemoController, DemoError, demo_scenario
from spacecraft_nodes.live.demo_state import DemoState, Series, decoder_verdict, sse_watch_text

NAMES = ['gyro_p', 'gyro_q', 'gyro_r', 'angle_phi', 'angle_theta', 'angle_psi']


def test_series_keeps_one_point_per_period_and_the_peak_survives():
    s = Series(period_s=0.1, window_s=10.0, reduce='max')
    for k in range(100):                      # 1 kHz for 0.1 s ... with one leap at k = 37
        s.add(k * 0.001, 1e-12 if k != 37 else 5.0)
    s.add(0.1, 0.0)                           # the next period closes the first
    assert s.as_json() == {'t': [0.1], 'v': [5.0]}
    mean = Series(period_s=0.5, window_s=1.0)
    for k in range(6):
        mean.add(k * 0.5, float(k))
    # a window of 2 points: the oldest periods fall out; each point is its period's mean
    assert mean.as_json() == {'t': [2.0, 2.5], 'v': [3.0, 4.0]}


def test_snapshot_is_strict_json_and_a_restart_forgets_the_old_graph():
    import math

    st = DemoState('sse')
    st.latest['scores'] = {'excl_1': math.inf, 'excl_2': 0.5}
    st.statuses.append({'status': 'applied'})
    snap = json.loads(json.dumps(st.snapshot(), allow_nan=False))
    assert snap['latest']['scores'] == {'excl_1': None, 'excl_2': 0.5}
    st.reset({'suite': 'nine'}, 'restart')
    snap = st.snapshot()
    assert (snap['statuses'], snap['latest'], snap['run_index']) == ([], {}, 1)


def test_series_rejects_an_unknown_reduction():
    with pytest.raises(ValueError, match='reduce must be mean, max or last'):
        Series(0.1, 1.0, reduce='median')


def test_verdict_rejected_fooled_clean():
    attack = [0, 0, 0, 0.087, 0, 0]
    assert decoder_verdict([0] * 6, [1, 1, 0, 1, 1, 1], NAMES)['verdict'] == 'clean'
    fooled = decoder_verdict(attack, [1, 1, 0, 1, 1, 1], NAMES)
    assert fooled['verdict'] == 'fooled' and fooled['attacked'] == [4] and fooled['excluded'] == [3]
    rejected = decoder_verdict(attack + [0, 0, 0], [1, 1, 1, 0, 1, 1, 1, 1, 1], NAMES + ['s1', 's2', 's3'])
    assert rejected['verdict'] == 'rejected' and 'sensor 4 (angle_phi)' in rejected['text']


def test_watch_text_names_the_blind_spot_only_for_angles_with_six_sensors():
    assert 'blind spot' in sse_watch_text(4, NAMES, 'six')
    assert 'isolates sensor 2' in sse_watch_text(2, NAMES, 'six')
    assert 'blind spot' not in sse_watch_text(4, NAMES + ['s1', 's2', 's3'], 'nine')


def test_encoding_watch_text_follows_the_attack():
    from spacecraft_nodes.live.demo_state import encoding_watch_text

    assert 'zero performance cost' in encoding_watch_text(False, True, False)
    assert 'invisible' in encoding_watch_text(True, False, False)
    assert 'latched' in encoding_watch_text(True, True, True)
    assert 'recover' in encoding_watch_text(False, True, True)


class _Feed:
    def __init__(self):
        self.sent, self.restart_config = [], None

    def send(self, text):
        self.sent.append(json.loads(text))


def test_sse_controls_become_inject_commands_or_a_restart():
    ctl = DemoController('sse', DemoState('sse'))
    with pytest.raises(DemoError, match='not running yet'):
        ctl.act({'action': 'attack', 'sensor': 4})
    ctl.feed = _Feed()
    ctl.act({'action': 'attack', 'sensor': 4, 'magnitude': 5})
    (start,) = ctl.feed.sent
    assert (start['kind'], start['action'], start['spec']) == ('sensor_attack', 'start',
                                                               {'type': 'bias', 'sensor': 4, 'bias_deg': 5.0})
    ctl.act({'action': 'attack', 'sensor': 2, 'magnitude': 1})     # a gyro: deg/s; the old one stopped first
    assert [c['action'] for c in ctl.feed.sent[1:]] == ['stop', 'start']
    assert ctl.feed.sent[-1]['spec'] == {'type': 'bias', 'sensor': 2, 'bias_deg_s': 1.0}
    with pytest.raises(DemoError, match='has sensors 1-6'):
        ctl.act({'action': 'attack', 'sensor': 7})
    with pytest.raises(DemoError, match='magnitude: must be between'):
        ctl.act({'action': 'attack', 'sensor': 1, 'magnitude': 1e9})
    with pytest.raises(DemoError, match="unknown action 'fly'"):
        ctl.act({'action': 'fly'})
    out = ctl.act({'action': 'suite', 'nine': True})
    assert out['done'] == 'restart' and ctl.feed.restart_config['suite'] == 'nine'
    # the restarted graph gets the running attack again
    (again,) = [json.loads(t) for t in ctl.startup_commands()]
    assert again['spec']['sensor'] == 2 and again['action'] == 'start'
    assert demo_scenario('sse', ctl.config, 10.0).plant.sensors == 'nine'


def test_encoding_controls():
    ctl = DemoController('encoding', DemoState('encoding'))
    ctl.feed = _Feed()
    ctl.act({'action': 'stealthy', 'on': True, 'r_a_n_m': 2})
    ctl.act({'action': 'stealthy', 'on': False})
    assert [(c['kind'], c['action']) for c in ctl.feed.sent] == [('stealthy_attack', 'start'), ('stealthy_attack', 'stop')]
    assert ctl.feed.sent[0]['spec'] == {'r_a_n_m': 2.0, 'target_axis': 'pitch'}
    with pytest.raises(DemoError, match='value: must be between 0 and 0.5'):
        ctl.act({'action': 'eps', 'value': 0.9})
    with pytest.raises(DemoError, match='violates the guard'):    # the scenario's own check
        ctl.act({'action': 'eps', 'value': 0.3})
    assert ctl.config['eps'] == 0.15 and ctl.feed.restart_config is None
    ctl.act({'action': 'eps', 'value': 0})
    classical = demo_scenario('encoding', ctl.config, 10.0)
    assert not classical.encoding.enabled and not classical.stealthy_attack.enabled
    assert demo_scenario('encoding', {'eps': 0.2}, 10.0).encoding.eps == 0.2


@pytest.mark.parametrize('argv, message', [
    (['run', 'step_response', '--live', '--live-port', '99999'], '--live-port must be 0..65535'),
    (['demo', 'sse', '--port', '70000'], '--port must be 0..65535'),
    (['live', '--port', '-1'], '--port must be 0..65535'),
])
def test_bad_ports_exit_2_with_one_line(argv, message, capsys):
    from spacecraft_nodes.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and '\n' not in err


def test_a_taken_port_exits_2(capsys):
    import socket

    from spacecraft_nodes.cli import main

    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(['demo', 'sse', '--port', str(port)]) == 2
    assert 'cannot serve the demo page' in capsys.readouterr().err
