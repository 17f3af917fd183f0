"""A stoppable Lemma-1 attack through the node graph: scheduled ``end_s`` and the live kind.

Both runs are the shortened unencoded attack of ``test_graph.py`` (encoding from 1.5 s, attack
from 1.8 s) stopped at 2.0 s and run on to 3.5 s, long enough for the observer (poles -4, -5 rad/s)
to see the true deviation again once the attacker no longer hides it.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from spacecraft_nodes.bag import read_bag
from spacecraft_nodes.encoding.core.continuous_loop import simulate_continuous_loop
from spacecraft_nodes.encoding.scenario import loop_config
from spacecraft_nodes.fault_diagnosis.analysis import read_string_topic
from spacecraft_nodes.run.orchestrator import run_scenario
from spacecraft_nodes.scenario import ScenarioError, load_scenario, resolve_scenario_path

T_START, T_END, T_RUN = 1.8, 2.0, 3.5
# unframed: a live command acts from the first frame that begins at or after its time, so only
# at F = 1 does the live window start on the scheduled window's sample
BASE = ['encoding.start_s=1.5', 'encoding_detector.calibration_window_s=0.2', f'duration_s={T_RUN}',
        'link.frame_samples=1']
SCHEDULED = BASE + [f'stealthy_attack.start_s={T_START}', f'stealthy_attack.end_s={T_END}']
PITCH = 'theta'


def _live_scenario(tmp_path):
    """The unencoded attack scenario with the attack started and stopped by live commands."""
    raw = yaml.safe_load(resolve_scenario_path('stealthy_attack_unencoded').read_text())
    raw['stealthy_attack']['enabled'] = False
    raw['events'] = [
        {'type': 'command', 't_s': T_START, 'command': {
            'id': 'go', 'kind': 'stealthy_attack', 'action': 'start', 'name': 'lemma1',
            'spec': {'r_a_n_m': 1.0, 'target_axis': 'pitch'}}},
        {'type': 'command', 't_s': 1.9, 'command': {
            'id': 'again', 'kind': 'stealthy_attack', 'action': 'start', 'name': 'other',
            'spec': {}}},
        {'type': 'command', 't_s': 1.9, 'command': {
            'id': 'wrong', 'kind': 'stealthy_attack', 'action': 'stop', 'name': 'other'}},
        {'type': 'command', 't_s': T_END, 'command': {
            'id': 'halt', 'kind': 'stealthy_attack', 'action': 'stop', 'name': 'lemma1'}},
        {'type': 'command', 't_s': 3.0, 'command': {
            'id': 'late', 'kind': 'stealthy_attack', 'action': 'stop', 'name': 'lemma1'}},
    ]
    path = tmp_path / 'live_stealthy.yaml'
    path.write_text(yaml.safe_dump(raw))
    return load_scenario(str(path), BASE)


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp('attack_end')
    out = {}
    for key, make in (('scheduled', lambda: load_scenario('stealthy_attack_unencoded', SCHEDULED)),
                      ('live', lambda: _live_scenario(root))):
        s = make()
        res = run_scenario(s, root / key, in_process=True, log=lambda m: None)
        assert res.ok, res.error
        out[key] = (s, res, read_bag(res.bag_dir))
    return out


def _window(t):
    return (t >= T_START - 1e-9) & (t < T_END - 1e-9)


def test_scheduled_end_stops_the_injection_and_resets_the_copy(runs):
    _, _, run = runs['scheduled']
    truth = run.get('/network/stealthy_attack')
    t = truth.stamp_s
    active = truth.column('active') > 0.5
    np.testing.assert_array_equal(active, _window(t))
    u_a = truth.values[:, 1:4]
    x_a = truth.values[:, -6:]
    assert np.all(u_a[t >= T_END - 1e-9] == 0.0) and np.all(x_a[t >= T_END - 1e-9] == 0.0)
    # at the start u_a = r_a on pitch exactly (x_a(t_s) = 0); the copy moved during the window
    first = int(np.flatnonzero(active)[0])
    assert u_a[first].tolist() == [0.0, 1.0, 0.0]
    assert np.max(np.abs(x_a[active])) > 0.0


def test_scheduled_end_matches_the_core_loop(runs):
    s, _, run = runs['scheduled']
    ref = simulate_continuous_loop(loop_config(s))
    x = run.get('/plant/state_truth').values
    scale = np.max(np.abs(ref.x))
    np.testing.assert_allclose(x, ref.x, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(run.get('/controller/estimate').values[:, :6], ref.x_hat,
                               rtol=0, atol=1e-12 * scale)
    np.testing.assert_array_equal(run.get('/network/stealthy_attack').column('active') > 0.5,
                                  _window(ref.t))


def test_after_the_end_the_observer_sees_the_true_deviation_again(runs):
    """During the attack the estimate is deceived (the gap grows); after the end the observer,
    fed the true measurement, closes the gap at its own rate (slowest pole 4 rad/s)."""
    _, _, run = runs['scheduled']
    truth, est = run.get('/plant/state_truth'), run.get('/controller/estimate')
    t = truth.stamp_s
    gap = np.abs(truth.column(PITCH) - est.column(PITCH))
    at_end = gap[np.argmin(np.abs(t - T_END))]
    assert at_end > 1e-4                                   # ~0.5 r_a / I_yy (0.2 s)^2 = 1.7e-3 rad
    assert gap[-1] < 0.05 * at_end                          # e^{-4 * 1.5} = 2.5e-3, with margin
    # the residual jumps when the attacker stops hiding the deviation
    res = run.get('/controller/residual')
    r = res.column('residual')
    assert np.max(r[res.stamp_s > T_END]) > 1e3 * np.max(r[_window(res.stamp_s)])


def test_live_start_and_stop_answer_and_equal_the_scheduled_window(runs):
    _, res, run = runs['live']
    status = [json.loads(d) for _, d in read_string_topic(res.bag_dir, '/sim/command_status')]
    final = {st['id']: st for st in status if st['status'] in ('applied', 'failed')}
    assert final['go']['status'] == 'applied' and final['go']['role'] == 'network'
    assert final['go']['tick'] == 1800 and final['halt']['tick'] == 2000
    assert final['halt']['status'] == 'applied'
    assert "named 'lemma1' is running already" in final['again']['reason']
    assert "no running stealthy attack named 'other' (running: lemma1)" in final['wrong']['reason']
    assert "no running stealthy attack named 'lemma1' (running: none)" in final['late']['reason']
    truth = run.get('/network/stealthy_attack')
    assert truth.stamp_s[0] == pytest.approx(T_START)    # ground truth from the live start on
    np.testing.assert_array_equal(truth.column('active') > 0.5, _window(truth.stamp_s))
    # the same attack as the scheduled one, sample for sample (to rounding)
    ref = runs['scheduled'][2]
    sched = ref.get('/network/stealthy_attack')
    keep = sched.stamp_s >= T_START - 1e-9
    np.testing.assert_allclose(truth.values, sched.values[keep], rtol=0, atol=1e-15)
    from spacecraft_nodes.analysis import analyze_run

    windows = analyze_run(run)['encoding']['attack_windows_s']
    assert windows == [[pytest.approx(T_START), pytest.approx(T_END)]]
    x, x_ref = run.get('/plant/state_truth').values, ref.get('/plant/state_truth').values
    np.testing.assert_allclose(x, x_ref, rtol=0, atol=1e-12 * np.max(np.abs(x_ref)))


@pytest.mark.parametrize('overrides, message', [
    (['stealthy_attack.end_s=4.0'], r'stealthy_attack\.end_s: the attack must end after it starts \(5 s\)'),
    (['stealthy_attack.end_s=-1'], r'stealthy_attack\.end_s: Input should be greater than 0'),
])
def test_bad_end_is_one_line_naming_the_field(overrides, message):
    with pytest.raises(ScenarioError, match=message) as err:
        load_scenario('stealthy_attack_unencoded', overrides)
    assert '\n' not in str(err.value)


def test_bad_end_in_a_live_command_exits_2_without_ros(capsys):
    from spacecraft_nodes.cli import main as cli_main

    code = cli_main(['inject', 'stealthy_attack', 'start', 'x', '--set', 'start_s=3',
                     '--set', 'end_s=2'])
    err = capsys.readouterr().err
    assert code == 2
    assert err.strip() == 'command error: spec.end_s: the attack must end after it starts (3 s) (got 2.0)'


def test_master_state_reconstructed_from_xi_alone():
    """y and z from x by the circuit's equations, against the master integrated in full."""
    from spacecraft_nodes.encoding.analysis import chua_state_from_xi
    from spacecraft_nodes.encoding.core.chua import ChuaMaster, ChuaParameters

    p, T = ChuaParameters(), 1e-3
    master = ChuaMaster(p)
    states = []
    for _ in range(3000):                       # 3 s at the 1 kHz link: ~60 turns of the scrolls
        states.append(master.state.copy())
        master.advance(0.0, T, 4)
    states = np.array(states)
    rebuilt = chua_state_from_xi(np.arange(3000) * T, states[:, 0], p)
    err, span = np.abs(rebuilt - states), np.ptp(states, axis=0)
    assert np.array_equal(rebuilt[:, 0], states[:, 0])
    assert np.all(np.median(err[:, 1:], axis=0) < 1e-3 * span[1:])     # 4th-order differences
    assert np.all(np.max(err[:, 1:], axis=0) < 0.05 * span[1:])         # worst at the breakpoints


def test_figures_show_the_attractor_and_the_whole_attack(runs, tmp_path, saved_figures):
    from spacecraft_nodes.analysis import analyze_run
    from spacecraft_nodes.plots import write_plots
    from tests.figures import lines

    _, _, run = runs['scheduled']
    paths = {p.name: p for p in write_plots(run, analyze_run(run), tmp_path)}
    assert {'encoding_sync.png', 'encoding_attractor.png', 'encoding_attack.png'} <= set(paths)
    ax3, ax2 = saved_figures[paths['encoding_attractor.png'].resolve()].axes
    x, _z = ax2.get_lines()[0].get_data()
    sync = run.get('/plant/chua_sync')
    np.testing.assert_array_equal(x, sync.column('xi'))          # the whole run's xi
    assert x.min() < -1.0 and x.max() > 1.0                        # both scrolls visited
    ax_u, ax_x, ax_r = saved_figures[paths['encoding_attack.png'].resolve()].axes
    t, u = lines(ax_u)['$u_a$ (pitch)']
    truth = run.get('/network/stealthy_attack')
    keep = truth.stamp_s >= t[0] - 1e-9
    np.testing.assert_array_equal(u, truth.column('u_a_y')[keep])
    assert t[0] < T_START and t[-1] == pytest.approx(T_RUN)       # before the attack to the end
    inside = (t >= T_START - 1e-9) & (t < T_END - 1e-9)
    assert u[inside][0] == 1.0 and np.all(np.diff(u[inside]) < 0)  # self-stabilising: u_a falls
    assert np.all(u[~inside] == 0.0)
    t_x, theta = lines(ax_x)[r'true $\theta$']
    state = run.get('/plant/state_truth')
    np.testing.assert_allclose(theta, np.rad2deg(state.column(PITCH)[state.stamp_s >= t_x[0] - 1e-9]))
