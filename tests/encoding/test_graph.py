"""Nonlinear encoding through the node graph: every claim checked from the bags.

The five shipped scenarios run in-process, shortened with --set overrides that keep the claims:
the encoding starts at 1.5 s (the slave is on the master to rounding, within 1e-12, from 1.4 s,
and the encoded and unencoded loops share the whole transient either way), the detector
calibrates over 0.2 s and arms at 1.7 s, the attack starts at 1.8 s and the runs end at 2.3 s.
"""
from __future__ import annotations

import json
import time

import numpy as np
import pytest
import rclpy
from rclpy.experimental import EventsExecutor

from spacecraft_nodes.encoding import cli as sweeps_encoding
from spacecraft_nodes.analysis import analyze_run
from spacecraft_nodes.bag import read_bag
from spacecraft_nodes.cli import main as cli_main
from spacecraft_nodes.encoding.compare import compare_figures, compare_runs
from spacecraft_nodes.graph.contract import load_contract
from spacecraft_nodes.encoding.core.continuous_loop import simulate_continuous_loop
from spacecraft_nodes.run.orchestrator import run_scenario
from spacecraft_nodes.plots import write_plots
from spacecraft_nodes.scenario import ScenarioError, load_scenario, node_parameters
from spacecraft_nodes.encoding.scenario import loop_config

T_ATTACK = 1.8
SHORT = ['encoding.start_s=1.5', 'encoding_detector.calibration_window_s=0.2', 'duration_s=2.3']
ATTACK = SHORT + [f'stealthy_attack.start_s={T_ATTACK}']
PITCH, ROLL = 'theta', 'phi'


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """Run every scenario once (module scope); name -> (scenario, RunData, analysis document)."""
    root = tmp_path_factory.mktemp('encoding')
    plan = {
        'sync': ('chua_sync', ['duration_s=1.0']),
        'on': ('encoding_no_attack', SHORT),
        'off': ('encoding_no_attack', SHORT + ['encoding.enabled=false']),
        'attack_off': ('stealthy_attack_unencoded', ATTACK),
        'attack_on': ('stealthy_attack_encoded', ATTACK),
        'roll_on': ('stealthy_roll_angle_encoded', ATTACK),
    }
    out = {}
    for key, (name, overrides) in plan.items():
        s = load_scenario(name, overrides)
        res = run_scenario(s, root / key, in_process=True, log=lambda m: None)
        assert res.ok, res.error
        assert res.ticks == s.n_ticks
        run = read_bag(res.bag_dir)
        out[key] = (s, run, analyze_run(run))
    return out


def test_slave_synchronises_below_1e_2_by_0_3_s_and_keeps_decaying(bags, tmp_path):
    _, run, doc = bags['sync']
    enc = doc['encoding']
    assert enc['sync_error_at_0_3s'] < 1e-2
    assert enc['sync_below_1e_2_from_s'] <= 0.3
    assert enc['sync_error_at_1s'] < 1e-8                      # decaying further
    assert enc['enabled'] is False and enc['attack'] is None
    assert 'alarms' not in doc                                   # no detector in this scenario
    figures = write_plots(run, doc, tmp_path)
    assert tmp_path / 'encoding_sync.png' in figures


def test_encoding_detector_diagnostics_agree_with_the_latched_alarm(bags):
    """/diagnostics (``encoding_detector: residual``): WARN while mu is calibrated, OK once armed,
    ERROR from the latched alarm on; a report once per second plus the changes, never per sample."""
    _, run, doc = bags['attack_on']
    entry = doc['diagnostics']['statuses']['encoding_detector: residual']
    assert doc['alarms']['encoding_detector'] == [pytest.approx(entry['first_error_s'])]
    assert entry['last_level'] == 'ERROR' and entry['last_message'] == 'alarm latched'
    # WARN from the first sample to the first armed one (/encoding_detector/alarm)
    alarm = run.get('/encoding_detector/alarm')
    armed = np.flatnonzero(alarm.column('armed') > 0.5)
    armed_s = float(alarm.stamp_s[armed[0]])
    assert entry['time_at_level_s']['WARN'] == pytest.approx(armed_s - alarm.stamp_s[0], abs=1e-9)
    assert entry['time_at_level_s']['OK'] == pytest.approx(entry['first_error_s'] - armed_s, abs=1e-9)
    assert entry['reports'] < len(alarm) / 100       # 2.3 s of 1-ms samples: the heartbeats and 2 changes


def _rows_at(series, t):
    """Rows of ``series`` stamped at the times ``t`` (first occurrence of each stamp)."""
    rows = [int(np.flatnonzero(np.isclose(series.stamp_s, ti, rtol=0, atol=1e-9))[0]) for ti in t]
    return series.values[rows]


def test_run_figures_show_the_recorded_data(bags, tmp_path, saved_figures):
    """encoding_sync.png draws the bag's xi and xi_hat over the first 2 s; the comparison figure
    draws each run's true and estimated pitch angle (deg) and the encoded run's residual."""
    from tests.figures import lines

    _, run, doc = bags['sync']
    (path,) = [p for p in write_plots(run, doc, tmp_path) if p.name == 'encoding_sync.png']
    top, _bottom = saved_figures[path.resolve()].axes
    t, xi = lines(top)[r'master $\xi$']
    _, xi_hat = lines(top)[r'slave $\hat\xi$']
    assert t[-1] <= t[0] + 2.0 + 1e-9 and len(t) > 100     # the first 2 s (or the whole run)
    sync, est = run.get('/plant/chua_sync'), run.get('/controller/estimate')
    np.testing.assert_array_equal(xi, _rows_at(sync, t)[:, sync.columns.index('xi')])
    np.testing.assert_array_equal(xi_hat, _rows_at(est, t)[:, est.columns.index('xi_hat')])

    off, on = bags['attack_off'][1], bags['attack_on'][1]
    (path,) = compare_figures(off, on, compare_runs(off, on), tmp_path)
    ax_r, ax_x, ax_e = saved_figures[path.resolve()].axes
    t, r_on = lines(ax_r)['encoding on']
    res = on.get('/controller/residual')
    r = _rows_at(res, t)[:, res.columns.index('residual')]
    np.testing.assert_array_equal(r_on[r > 0], r[r > 0])
    for label, bag in (('encoding off', off), ('encoding on', on)):
        truth, estimate = bag.get('/plant/state_truth'), bag.get('/controller/estimate')
        np.testing.assert_allclose(lines(ax_x)[label][1],
                                   np.rad2deg(_rows_at(truth, t)[:, truth.columns.index('theta')]))
        np.testing.assert_allclose(lines(ax_e)[label][1],
                                   np.rad2deg(_rows_at(estimate, t)[:, estimate.columns.index('theta')]))
    assert ax_x.get_ylabel() == r'true $\theta$ (deg)'


def test_graph_equals_the_pure_core_loop_bit_for_bit(bags):
    s, run, _ = bags['attack_on']
    ref = simulate_continuous_loop(loop_config(s))
    np.testing.assert_array_equal(run.get('/plant/state_truth').values, ref.x)
    est = run.get('/controller/estimate')
    np.testing.assert_array_equal(est.values[:, :6], ref.x_hat)
    np.testing.assert_array_equal(est.column('xi_hat'), ref.xi_hat)
    np.testing.assert_array_equal(run.get('/plant/chua_sync').column('xi'), ref.xi)
    np.testing.assert_array_equal(run.get('/controller/residual').column('residual'), ref.residual)
    np.testing.assert_array_equal(run.get('/controller/torque_cmd').values, ref.u_tx)
    np.testing.assert_array_equal(run.get('/plant/torque_applied').values, ref.u_rx[:-1])
    np.testing.assert_array_equal(run.get('/encoding_detector/alarm').column('alarm') > 0.5,
                                  ref.alarm)


def test_encoding_costs_nothing_without_attack(bags):
    _, on, doc_on = bags['on']
    _, off, doc_off = bags['off']
    cmp = compare_runs(off, on)
    assert cmp['trajectory']['common_samples'] == len(on.get('/plant/state_truth'))
    assert cmp['trajectory']['relative_difference'] < 1e-9
    assert cmp['trajectory']['within_1e_9'] is True
    assert cmp['estimate']['relative_difference'] < 1e-9
    # ... while the encoding really is on: the transmitted torque differs from the unencoded one
    u_on = on.get('/controller/torque_cmd').values
    u_off = off.get('/controller/torque_cmd').values
    t = on.get('/controller/torque_cmd').stamp_s
    assert np.max(np.abs(u_on - u_off)[t >= 1.5]) > 1e-2 * np.max(np.abs(u_off))
    for doc in (doc_on, doc_off):
        assert doc['alarms'] == {'encoding_detector': []}
        assert doc['encoding']['residual_max'] < doc['encoding']['mu']
        assert doc['encoding']['encoder_guard_count'] == doc['encoding']['decoder_guard_count'] == 0
    assert doc_on['encoding']['enabled'] and not doc_off['encoding']['enabled']


def test_unencoded_stealthy_attack_leaves_the_residual_at_its_floor_and_drives_the_attitude(bags):
    _, run, doc = bags['attack_off']
    enc = doc['encoding']
    assert enc['attack_start_s'] == pytest.approx(T_ATTACK)
    assert enc['detection_delay_s'] is None and doc['alarms'] == {'encoding_detector': []}
    assert enc['residual_peak_after_attack'] < enc['mu']
    assert enc['residual_jump_decades'] < 1.0                  # at the float64 floor
    a = enc['attack']
    assert a['target_axis'] == 'pitch' and a['r_a_n_m'] == pytest.approx(1.0)
    # against the same loop without the attack: the truth is driven off, the estimate is not
    cmp = compare_runs(bags['off'][1], run)
    assert cmp['trajectory']['max_abs_difference'][PITCH] > 5e-3      # ~0.5 r_a/I t^2 = 0.01 rad
    assert cmp['estimate']['max_abs_difference'][PITCH] < 1e-12      # perfectly deceived
    assert a['deception_gap_deg'] > 0.3


def test_encoded_stealthy_attack_is_detected_at_the_injection(bags, tmp_path):
    _, run, doc = bags['attack_on']
    enc = doc['encoding']
    assert enc['residual_jump_decades'] > 10                   # many decades above the floor
    assert enc['residual_peak_over_mu_decades'] > 5            # ... and above mu
    assert 0 < enc['detection_delay_s'] <= 0.05
    assert doc['alarms']['encoding_detector'] == [pytest.approx(T_ATTACK + enc['detection_delay_s'])]
    assert enc['false_alarms_s'] == []
    cmp = compare_runs(bags['on'][1], run)
    true_dev = cmp['trajectory']['max_abs_difference'][PITCH]
    est_dev = cmp['estimate']['max_abs_difference'][PITCH]
    assert true_dev > 5e-3 and est_dev < 0.2 * true_dev      # estimate stays put, truth drifts
    # the three-panel figure, encoding off against on
    pair = compare_runs(bags['attack_off'][1], run)
    assert pair['encoding']['a']['enabled'] is False and pair['encoding']['b']['enabled'] is True
    assert compare_figures(bags['attack_off'][1], run, pair, tmp_path) == \
        [tmp_path / 'encoding_comparison.png']


def test_roll_angle_attack_is_detected_with_encoding(bags):
    _, _, doc = bags['roll_on']
    enc = doc['encoding']
    assert enc['attack']['target_axis'] == 'roll'
    assert 0 < enc['detection_delay_s'] <= 0.05
    assert len(doc['alarms']['encoding_detector']) == 1
    cmp = compare_runs(bags['on'][1], bags['roll_on'][1])
    assert cmp['trajectory']['max_abs_difference'][ROLL] > 1e-3


def test_cli_analyze_and_compare_json(bags, capsys):
    off, on = bags['off'][1].path, bags['on'][1].path
    assert cli_main(['analyze', str(bags['attack_on'][1].path), '--json']) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc['encoding']['detection_delay_s'] <= 0.05 and doc['alarms']['encoding_detector']
    assert cli_main(['compare', str(off), str(on), '--json']) == 0
    cmp = json.loads(capsys.readouterr().out)
    assert cmp['schema'] == 'spacecraft_nodes.encoding.compare/1'
    assert cmp['trajectory']['relative_difference'] < 1e-9
    assert cli_main(['analyze', str(bags['attack_on'][1].path)]) == 0
    text = capsys.readouterr().out
    assert 'stealthy attack at 1.800 s' in text and 'alarm encoding_detector: latched' in text


@pytest.mark.parametrize('name, override, field', [
    ('chua_sync', 'observer.enabled=false', 'chua.enabled'),
    ('encoding_no_attack', 'chua.enabled=false', 'encoding.enabled'),
    ('stealthy_attack_encoded', 'encoding.eps=0.3', 'encoding.eps'),
    ('stealthy_attack_encoded', 'stealthy_attack.start_s=1.0', 'stealthy_attack.start_s'),
    ('stealthy_attack_encoded', 'sample_time_s=0.01', 'sample_time_s'),
    ('stealthy_attack_encoded', 'chua.lc=eight', 'chua.lc'),
    ('stealthy_attack_encoded', 'stealthy_attack.target_axis=up', 'stealthy_attack.target_axis'),
])
def test_bad_encoding_scenarios_give_one_line_naming_the_field(name, override, field):
    with pytest.raises(ScenarioError, match='^scenario error: ') as err:
        load_scenario(name, [override])
    msg = str(err.value)
    assert '\n' not in msg and msg.startswith('scenario error:')
    assert f'.yaml: {field}: ' in msg, msg


def test_layer_parameters_reach_the_nodes():
    p = node_parameters(load_scenario('stealthy_attack_encoded'))
    assert p['plant']['observer.enabled'] and p['plant']['chua.enabled'] and p['plant']['encoding.enabled']
    assert p['controller']['observer.enabled'] and p['controller']['chua.lc'] == 8.0
    assert p['network']['stealthy_attack.enabled'] and p['network']['stealthy_attack.start_s'] == 5.0
    assert p['encoding_detector']['encoding_detector.mu'] == 0.0
    assert p['encoding_detector']['encoding_detector.calibration_start_s'] == 2.0
    # the off switches of a scenario without the layer
    q = node_parameters(load_scenario('step_response'))
    assert not (q['plant']['observer.enabled'] or q['plant']['chua.enabled']
                or q['controller']['observer.enabled'] or q['network']['stealthy_attack.enabled'])


def test_detector_node_publishes_only_what_the_contract_lists():
    from spacecraft_nodes.graph.detector_node import EncodingDetectorNode

    contract = load_contract()
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = EncodingDetectorNode(context=ctx)
        ex = EventsExecutor(context=ctx)
        ex.add_node(node)
        # the node's own publishers show in the graph once its cache has seen them; the
        # deadline only stops a hang and is far beyond any load
        deadline = time.monotonic() + 300
        published = {}
        while '/encoding_detector/alarm' not in published and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
            published = dict(node.get_publisher_names_and_types_by_node(node.get_name(), '/'))
        allowed = {t.name: t.type for t in contract.published_by('encoding_detector',
                                                                 include_infrastructure=True)}
        assert '/encoding_detector/alarm' in published
        for topic, types in published.items():
            assert topic in allowed and allowed[topic] in types
        ex.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_sweeps_print_a_table_and_write_figure_and_json(tmp_path, monkeypatch, capsys, saved_figures):
    """Each sweep's figure draws the numbers of its JSON file."""
    from tests.figures import lines

    monkeypatch.setattr(sweeps_encoding, 'LOOP_KNOBS', {'encoding_start_s': 1.5, 'calibration_window_s': 0.2})
    monkeypatch.setattr(sweeps_encoding, 'EPS_VALUES', (1e-9, 0.15))
    monkeypatch.setattr(sweeps_encoding, 'R_A_VALUES_N_M', (0.5, 1.0, 2.0))
    monkeypatch.setattr(sweeps_encoding, 'EPSILON_POST_ATTACK_S', 0.3)
    monkeypatch.setattr(sweeps_encoding, 'ATTACK_MAGNITUDE_POST_ATTACK_S', 0.5)
    assert cli_main(['sweep', 'epsilon', '--out', str(tmp_path)]) == 0
    out = capsys.readouterr()
    assert 'peak_residual' in out.out and '[epsilon]' in out.err and '2/2' in out.err
    data = json.loads((tmp_path / 'epsilon_sweep.json').read_text())
    assert data['detection_delay_s'][0] is None and data['detection_delay_s'][1] <= 0.05
    assert (tmp_path / 'epsilon_sweep.png').is_file()
    ax_p, ax_d = saved_figures[(tmp_path / 'epsilon_sweep.png').resolve()].axes
    x, y = lines(ax_p)['peak residual']
    np.testing.assert_array_equal(x, data['eps'])
    np.testing.assert_allclose(y, data['peak_residual'])
    x, y = lines(ax_d)['detection delay']
    assert x.tolist() == [0.15] and y.tolist() == [pytest.approx(data['detection_delay_s'][1])]
    np.testing.assert_allclose(lines(ax_d)['not detected'][0], [1e-9])
    assert cli_main(['sweep', 'attack-magnitude', '--out', str(tmp_path)]) == 0
    out = capsys.readouterr()
    assert 'R^2 = ' in out.out and '[attack_magnitude]' in out.err
    data = json.loads((tmp_path / 'attack_magnitude_sweep.json').read_text())
    assert data['r_squared'] > 0.999999
    assert (tmp_path / 'attack_magnitude_sweep.png').is_file()
    (ax,) = saved_figures[(tmp_path / 'attack_magnitude_sweep.png').resolve()].axes
    x, y = lines(ax)['peak deviation']
    np.testing.assert_array_equal(x, [0.5, 1.0, 2.0])
    np.testing.assert_allclose(y, np.rad2deg(data['peak_attitude_deviation_rad']))


@pytest.mark.parametrize('frame_samples', [10, 1])
def test_multiprocess_encoded_attack_matches_in_process(tmp_path, frame_samples):
    """Separate processes, the whole layer (circuits, encoding, attacker, detector): same samples,
    framed as shipped and unframed."""
    s = load_scenario('stealthy_attack_encoded', ['encoding.start_s=0.1', 'duration_s=0.4',
                                                  'encoding_detector.calibration_window_s=0.1',
                                                  'stealthy_attack.start_s=0.3',
                                                  f'link.frame_samples={frame_samples}'])
    assert s.link.framed == (frame_samples > 1)
    multi = run_scenario(s, tmp_path / 'multi', log=lambda m: None)
    assert multi.ok, multi.error
    single = run_scenario(s, tmp_path / 'single', in_process=True, log=lambda m: None)
    a, b = read_bag(multi.bag_dir), read_bag(single.bag_dir)
    assert a.counts == b.counts
    for topic in ('/plant/state_truth', '/plant/chua_sync', '/controller/estimate',
                  '/controller/residual', '/network/stealthy_attack', '/encoding_detector/alarm'):
        np.testing.assert_array_equal(a.get(topic).values, b.get(topic).values)
    doc = analyze_run(a)
    assert doc['mode'] == 'multi-process'
    assert doc['encoding']['sync_error_at_0_3s'] < 1e-2
    assert doc['encoding'] == analyze_run(b)['encoding']


def test_default_master_state_parameter_is_the_shipped_attractor_point():
    """The plant's master state, by default and in a shipped scenario, is the literal
    chua.MASTER_INITIAL_STATE (tests/encoding/core/test_chua.py checks it is on the attractor)."""
    from spacecraft_nodes.encoding.core.chua import MASTER_INITIAL_STATE

    for name in ('chua_sync', 'stealthy_attack_encoded'):
        plant = node_parameters(load_scenario(name))['plant']
        assert plant['chua.master_initial_state'] == list(MASTER_INITIAL_STATE)


def test_zero_cost_survives_link_delays_and_drops(tmp_path):
    """Pairing by stamp: the plant decodes each delayed command with the xi of its own stamp, and
    the controller pairs measurement and sync scalar by stamp although the link drops them
    independently; the encoded loop still equals the unencoded one."""
    over = ['encoding.start_s=1.5', 'duration_s=2.0', 'encoding_detector.enabled=false',
            'link.uplink.delay_ticks=2', 'link.downlink.delay_ticks=1',
            'link.uplink.drop_probability=0.05']
    runs = []
    for name, extra in (('on', []), ('off', ['encoding.enabled=false'])):
        s = load_scenario('encoding_no_attack', over + extra)
        res = run_scenario(s, tmp_path / name, in_process=True, log=lambda m: None)
        assert res.ok, res.error
        runs.append(read_bag(res.bag_dir))
    on, off = runs
    assert len(on.get('/controller/measurement')) < 0.99 * len(on.get('/plant/measurement'))
    assert len(on.get('/controller/chua_sync')) < 0.99 * len(on.get('/plant/chua_sync'))
    cmp = compare_runs(off, on)
    assert cmp['trajectory']['relative_difference'] < 1e-9
    u_on, u_off = on.get('/controller/torque_cmd').values, off.get('/controller/torque_cmd').values
    assert u_on.shape == u_off.shape and np.max(np.abs(u_on - u_off)) > 1e-2 * np.max(np.abs(u_off))
    assert analyze_run(on)['encoding']['sync_error_at_1s'] < 1e-6
