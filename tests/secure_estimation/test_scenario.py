"""The secure-estimation scenario sections, the attack spec (also a live-command spec), the CLI."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pydantic import ValidationError

from spacecraft_nodes import cli
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.graph.hooks import entries_of
from spacecraft_nodes.scenario import ScenarioError, load_scenario, node_parameters
from spacecraft_nodes.secure_estimation.core.sensor_attacks import SensorAttackError
from spacecraft_nodes.secure_estimation.hooks import attack_from_entry
from spacecraft_nodes.secure_estimation.scenario import SensorAttackSpec, attack_entries



def parse(specs, suite_name):
    params = attack_entries([SensorAttackSpec.model_validate(x) for x in specs], suite_name)
    return [attack_from_entry(e) for e in entries_of(params, 'sensor_attacks')]

SSE_SCENARIOS = ('sse_rate_gyro_attack', 'sse_roll_angle_attack', 'sse9_roll_angle_attack',
                 'sse9_summation_attack', 'sse_compact_roll_angle_attack')


@pytest.mark.parametrize('name', SSE_SCENARIOS)
def test_shipped_sse_scenarios_validate_and_enable_the_estimator(name):
    s = load_scenario(name)
    assert s.secure_estimator.enabled and s.sensor_attacks
    assert s.sensor_attacks[0].start_s == 40.0
    p = node_parameters(s)
    assert p['network']['sensor_attacks.publish_truth'] is True
    attacks = [attack_from_entry(e) for e in entries_of(p['network'], 'sensor_attacks')]
    assert len(attacks) == 1
    assert p['secure_estimator']['plant.sensors'] == s.plant.sensors


@pytest.mark.parametrize('override, message', [
    ('sensor_attacks.0.sensor=12', "sensor_attacks.0.sensor: sensor number 12 is outside 1..6 for the 'six' suite (got 12)"),
    ('sensor_attacks.0.bias_deg_s=.nan', 'sensor_attacks.0.bias_deg_s: Input should be a finite number (got nan)'),
    ('sensor_attacks.0.sensor=angle_phi', 'sensor_attacks.0.bias_deg_s: sensor 4 (angle_phi) measures rad; give bias_deg instead'),
    ('sensor_attacks.0.sensor=bogus', "sensor_attacks.0.sensor: unknown sensor channel 'bogus'"),
    ('sensor_attacks.0.frequency_hz=1.0', 'sensor_attacks.0.frequency_hz: not a field of a bias attack'),
    ('sensor_attacks.0.end_s=10', 'sensor_attacks.0.end_s: must be later than start_s (40.0)'),
    ('secure_estimator.attacks=2', "secure_estimator.attacks: M = 2 is infeasible for the 'six' suite"),
    ('secure_estimator.decay_radius=1.5', 'secure_estimator.decay_radius: Input should be less than or equal to 1'),
])
def test_bad_attack_or_estimator_fields_give_one_line_naming_the_field(override, message):
    with pytest.raises(ScenarioError, match='^scenario error: sse_rate_gyro_attack.yaml: ') as exc:
        load_scenario('sse_rate_gyro_attack', [override])
    text = str(exc.value)
    assert '\n' not in text
    assert text.startswith('scenario error: sse_rate_gyro_attack.yaml: ')
    assert message in text


def test_the_spec_validates_a_live_command_without_a_schedule():
    # the spec of a live command {"kind": "sensor_attack", "spec": {...}}: no start_s needed
    spec = SensorAttackSpec.model_validate_json('{"type": "bias", "sensor": 4, "bias_deg": 5.0}')
    assert spec.start_s is None
    attack = spec.to_attack(sensor_suite('six'), start_s=12.3)
    assert attack.start_s == 12.3 and math.isinf(attack.end_s)
    assert attack.magnitude == pytest.approx((math.radians(5.0),))
    with pytest.raises(ValidationError, match='frequency_hz') as exc:
        SensorAttackSpec.model_validate({'type': 'sinusoid', 'sensor': 'gyro_q', 'amplitude_deg_s': 1.0})
    assert exc.value.errors()[0]['loc'] == ('frequency_hz',)
    with pytest.raises(ValidationError, match='bias_deg') as exc:
        SensorAttackSpec.model_validate({'type': 'bias', 'sensor': 2})
    assert exc.value.errors()[0]['loc'] == ('bias_deg',)


def test_every_attack_type_reaches_the_core_in_si_units():
    suite = sensor_suite('nine')
    specs = [
        {'type': 'bias', 'sensor': [1, 'gyro_q'], 'start_s': 1.0, 'bias_deg_s': 2.0},
        {'type': 'ramp', 'sensor': 7, 'start_s': 1.0, 'end_s': 5.0, 'slope_deg_per_s': 0.5},
        {'type': 'sinusoid', 'sensor': 'angle_psi', 'start_s': 0.0, 'amplitude_deg': 1.0,
         'frequency_hz': 0.25, 'phase_deg': 90.0},
        {'type': 'replay', 'sensor': 4, 'start_s': 3.0, 'record_start_s': 0.0, 'record_end_s': 1.0},
    ]
    bias, ramp, sine, rep = parse(specs, suite.name)
    assert bias.channels == (1, 2) and bias.magnitude == pytest.approx((math.radians(2.0),) * 2)
    assert ramp.offsets(3.0, None) == pytest.approx([math.radians(1.0)])
    assert sine.offsets(0.0, None) == pytest.approx([math.radians(1.0)])    # phase 90 deg
    assert (rep.record_start_s, rep.record_end_s, rep.channels) == (0.0, 1.0, (4,))


def test_a_bad_parameter_entry_is_refused_with_its_field():
    with pytest.raises(SensorAttackError, match='unknown attack type'):
        attack_from_entry({'type': 'wobble', 'channels': [1], 'start_s': 0.0})
    s = load_scenario('sse_roll_angle_attack')
    assert entries_of(node_parameters(s)['network'], 'sensor_attacks') == [
        {'type': 'bias', 'channels': [4], 'start_s': 40.0, 'channel_unit': 'rad',
         'magnitude': [pytest.approx(math.radians(5.0))]}]


# ---------------------------------------------------------------------- command line
def _cli(capsys, *argv):
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_observability_cli_six_nine_compact(capsys):
    code, out, _ = _cli(capsys, 'observability', '--sensors', '6')
    assert code == 0
    assert '(N-2M) = 4-sensor subsets: 3 of 15 observable: {1,4,5,6} {2,4,5,6} {3,4,5,6}' in out
    assert 'attack isolable on sensors: 1, 2, 3' in out
    assert 'blind sensors (every observable candidate uses them): 4, 5, 6' in out
    code, out, _ = _cli(capsys, 'observability', '--sensors', '6', '--attacks', '2')
    assert code == 0
    assert '(N-M) = 4-sensor subsets: 3 of 15 observable: {1,4,5,6} {2,4,5,6} {3,4,5,6}' in out
    assert 'secure estimator for M = 2: INFEASIBLE' in out
    code, out, _ = _cli(capsys, 'observability', '--sensors', '9')
    assert '(N-2M) = 7-sensor subsets: 36 of 36 observable (all)' in out
    assert 'Theorem 1 (N > 2M and every (N-2M)-subset observable): HOLDS' in out
    code, out, _ = _cli(capsys, 'observability', '--sensors', 'compact')
    assert '(N-2M) = 4-sensor subsets: 15 of 15 observable (all)' in out
    assert 'HOLDS' in out and 'attack isolable on sensors: 1, 2, 3, 4, 5, 6' in out
    code, out, _ = _cli(capsys, 'observability', '--sensors', '9', '--json')
    doc = json.loads(out)
    assert doc['theorem1_holds'] and len(doc['observable_level2']) == 36 and doc['estimator_feasible']
    code, out, _ = _cli(capsys, 'observability', '--sensors', '6', '--attacks', '2', '--json')
    doc = json.loads(out)
    assert doc['estimator_feasible'] is False
    assert doc['observable_level1'] == [[1, 4, 5, 6], [2, 4, 5, 6], [3, 4, 5, 6]]


@pytest.mark.parametrize('argv, message', [
    (('observability', '--sensors', '7'), "error: --sensors: unknown sensor suite '7'; use 6, 9 or compact"),
    (('observability', '--sensors', '6', '--attacks', 'two'), "error: --attacks: expected an integer"),
    (('observability', '--sensors', '6', '--attacks', '6'), 'error: --attacks: the attack budget M must be an integer in 0..5'),
    (('run', 'sse_rate_gyro_attack', '--set', 'sensor_attacks.0.sensor=12'),
     'scenario error: sse_rate_gyro_attack.yaml: sensor_attacks.0.sensor: sensor number 12 is outside 1..6'),
    (('run', 'sse_rate_gyro_attack', '--set', 'sensor_attacks.0.bias_deg_s=.nan'),
     'scenario error: sse_rate_gyro_attack.yaml: sensor_attacks.0.bias_deg_s: Input should be a finite number (got nan)'),
])
def test_cli_bad_input_exits_2_with_one_line(capsys, tmp_path, argv, message):
    if argv[0] == 'run':
        argv = argv + ('--bag', str(tmp_path / 'bag'))
    code, out, err = _cli(capsys, *argv)
    assert code == 2
    assert err.strip().startswith(message)
    assert len(err.strip().splitlines()) == 1 and 'Traceback' not in err
    assert not (tmp_path / 'bag').exists()


def test_sweep_sse_bias_prints_the_table_and_writes_figure_and_json(capsys, tmp_path, saved_figures):
    """The figure draws one line per (suite, sensor) of the JSON rows: magnitude against
    100 x the decoded-correct fraction, rate attacks and angle attacks on their own axes."""
    from tests.figures import lines

    code, out, err = _cli(capsys, 'sweep', 'sse-bias', '--out', str(tmp_path))
    assert code == 0
    assert 'six      sensor 2 (gyro_q): 8/8 correct for 0.05-10 deg/s -> decoded correctly' in out
    assert 'six      sensor 4 (angle_phi): 0/8 correct for 0.5-90 deg -> decoded wrongly' in out
    assert 'nine     sensor 4 (angle_phi): 8/8 correct for 0.5-90 deg -> decoded correctly' in out
    # one progress bar per campaign on stderr; every run archived
    assert '[sse_bias_rates]' in err and '24/24' in err and '[sse_bias_angles]' in err and '32/32' in err
    assert (tmp_path / 'sse_bias_angles' / 'runs' / '31' / 'run.json').is_file()
    doc = json.loads((tmp_path / 'sse_bias_sweep.json').read_text())
    rows = doc['rows']
    assert len(rows) == 56
    fig = saved_figures[(tmp_path / 'sse_bias_sweep.png').resolve()]
    drawn = {}
    for ax in fig.axes:
        for label, xy in lines(ax).items():
            drawn[label] = (ax.get_xlabel(), *xy)
    expected = {}
    for r in rows:
        e = expected.setdefault(f"{r['suite']}: sensor {r['sensor']} ({r['channel']})",
                                (f"bias magnitude ({r['unit']})", [], []))
        e[1].append(r['magnitude'])
        e[2].append(100 * r['decoded_correct_fraction'])
    assert set(drawn) == set(expected)
    for label, (xlabel, x, y) in expected.items():
        assert drawn[label][0] == xlabel
        np.testing.assert_allclose(drawn[label][1], x)
        np.testing.assert_allclose(drawn[label][2], y)
    assert all(r['decoded_correctly'] for r in rows if r['suite'] == 'six' and r['unit'] == 'deg/s')
    assert not any(r['decoded_correctly'] for r in rows if r['suite'] == 'six' and r['unit'] == 'deg')
    assert all(r['decoded_correctly'] for r in rows if r['suite'] == 'nine')
    assert np.isclose(min(r['magnitude'] for r in rows if r['unit'] == 'deg/s'), 0.05)


# ---------------------------------------------------------------------- noise bound, window mode
def _estimator_parameters(name='sse_rate_gyro_attack', overrides=()):
    return node_parameters(load_scenario(name, list(overrides)))['secure_estimator']


def test_the_noise_bound_is_two_sigmas_of_the_noise_section_per_channel_in_si():
    p = _estimator_parameters()                        # gyro 0.05 deg/s, angle 0.01 deg
    gyro, angle = math.radians(2 * 0.05), math.radians(2 * 0.01)
    assert p['secure_estimator.noise_bound'] == pytest.approx([gyro] * 3 + [angle] * 3, rel=1e-12)
    nine = _estimator_parameters('sse9_summation_attack')['secure_estimator.noise_bound']
    assert nine == pytest.approx([gyro] * 3 + [angle] * 6, rel=1e-12)    # summation: rad
    compact = _estimator_parameters('sse_compact_roll_angle_attack')['secure_estimator.noise_bound']
    assert compact == pytest.approx([angle] * 6, rel=1e-12)              # every channel in rad
    p = _estimator_parameters(overrides=['secure_estimator.noise_bound_sigmas=4',
                                         'noise.gyro_sigma_deg_s=0.1'])
    assert p['secure_estimator.noise_bound'][:3] == pytest.approx([math.radians(0.4)] * 3)
    assert _estimator_parameters(overrides=['noise.enabled=false'])[
        'secure_estimator.noise_bound'] == [0.0] * 6                     # noise off: 0


def test_an_explicit_noise_bound_replaces_the_derived_one_for_its_channels():
    p = _estimator_parameters(overrides=['secure_estimator.gyro_noise_bound_deg_s=0.3'])
    assert p['secure_estimator.noise_bound'] == pytest.approx(
        [math.radians(0.3)] * 3 + [math.radians(0.02)] * 3)
    p = _estimator_parameters(overrides=['noise.enabled=false',
                                         'secure_estimator.angle_noise_bound_deg=0.05'])
    assert p['secure_estimator.noise_bound'] == pytest.approx([0.0] * 3 + [math.radians(0.05)] * 3)


def test_initial_error_bound_and_mode_reach_the_node_typed_and_in_si():
    p = _estimator_parameters()
    assert p['secure_estimator.initial_error_bound_rad'] == -1.0        # not stated
    assert p['secure_estimator.mode'] == 'recursive'
    assert p['secure_estimator.window_samples'] == 6                    # n, resolved
    p = _estimator_parameters(overrides=['secure_estimator.initial_error_bound_deg=10'])
    assert p['secure_estimator.initial_error_bound_rad'] == pytest.approx(math.radians(10.0))
    p = _estimator_parameters(overrides=['secure_estimator.mode=window',
                                         'secure_estimator.window_samples=8'])
    assert (p['secure_estimator.mode'], p['secure_estimator.window_samples']) == ('window', 8)
    for name, value in p.items():                      # typed like the rest: no None
        assert isinstance(value, (bool, int, float, str, list)), name


@pytest.mark.parametrize('overrides, message', [
    (['secure_estimator.noise_bound_sigmas=-1'],
     'secure_estimator.noise_bound_sigmas: Input should be greater than or equal to 0 (got -1)'),
    (['secure_estimator.gyro_noise_bound_deg_s=.nan'],
     'secure_estimator.gyro_noise_bound_deg_s: Input should be a finite number (got nan)'),
    (['secure_estimator.angle_noise_bound_deg=small'],
     "secure_estimator.angle_noise_bound_deg: Input should be a valid number (got 'small')"),
    (['secure_estimator.initial_error_bound_deg=-2'],
     'secure_estimator.initial_error_bound_deg: Input should be greater than or equal to 0 (got -2)'),
    (['secure_estimator.mode=batch'],
     "secure_estimator.mode: Input should be 'recursive' or 'window' (got 'batch')"),
    (['secure_estimator.window_samples=8'],
     'secure_estimator.window_samples: only with mode: window (the recursive bank has no window) (got 8)'),
    (['secure_estimator.mode=window', 'secure_estimator.initial_error_bound_deg=1'],
     'secure_estimator.initial_error_bound_deg: only with mode: recursive (a window decision uses no prior x_hat(0)) (got 1.0)'),
    (['secure_estimator.mode=window', 'secure_estimator.window_samples=0'],
     'secure_estimator.window_samples: Input should be greater than or equal to 1 (got 0)'),
    (['secure_estimator.mode=window', 'secure_estimator.window_samples=501'],
     'secure_estimator.window_samples: Input should be less than or equal to 500 (got 501)'),
    (['secure_estimator.mode=window', 'secure_estimator.window_samples=1'],
     'secure_estimator.window_samples: sensor subset [2, 3, 4, 5, 6] is not observable within a window of 1 samples (rank O_J < 6); lengthen the window (got 1)'),
    (['secure_estimator.mode=window', 'secure_estimator.window_samples=20', 'duration_s=1'],
     'secure_estimator.window_samples: a window of 20 samples is longer than the run (11 samples) (got 20)'),
])
def test_bad_noise_bound_or_window_fields_give_one_line_naming_the_field(overrides, message):
    with pytest.raises(ScenarioError, match='^scenario error: sse_rate_gyro_attack.yaml: ') as exc:
        load_scenario('sse_rate_gyro_attack', overrides)
    text = str(exc.value)
    assert '\n' not in text and message in text


def test_observability_cli_counts_the_observers_the_estimator_builds(capsys):
    from spacecraft_nodes.secure_estimation.core.secure_estimator import SecureStateEstimator

    for sensors, suite, attacks in (('6', 'six', 0), ('6', 'six', 1), ('9', 'nine', 0),
                                    ('9', 'nine', 1), ('compact', 'compact', 1)):
        est = SecureStateEstimator.from_suite(suite, attacks)
        n1, n2 = len(est.subsets), len(est.level2_subsets)
        assert n1 + n2 == est.n_observers
        code, out, _ = _cli(capsys, 'observability', '--sensors', sensors, '--attacks', str(attacks))
        assert code == 0
        assert f'secure estimator for M = {attacks}: feasible - a bank of {n1} level-1 + {n2} ' \
               'level-2 observers' in out
        code, out, _ = _cli(capsys, 'observability', '--sensors', sensors, '--attacks',
                            str(attacks), '--json')
        assert json.loads(out)['estimator_observers'] == {'level1': n1, 'level2': n2}
    est = SecureStateEstimator.from_suite('six', 0)
    assert (len(est.subsets), len(est.level2_subsets)) == (1, 0)        # one plain observer
