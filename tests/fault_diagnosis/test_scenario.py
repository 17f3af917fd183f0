"""Scenario sections of the fault-diagnosis layer: validation, parameters, live spec."""
import json
import math

import pytest

from spacecraft_nodes.graph.commands import KINDS, CommandError, parse_command
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.graph.hooks import entries_of
from spacecraft_nodes.scenario import ScenarioError, load_scenario, node_parameters
from spacecraft_nodes.fault_diagnosis.hooks import fault_from_entry
from spacecraft_nodes.fault_diagnosis.scenario import FaultSpec
from spacecraft_nodes.fault_diagnosis.core.faults import FaultError


SHIPPED = ('uio_pitch_gyro_bias', 'uio_angle_sensor_bias', 'uio_two_faults', 'uio_fault_free')


def test_shipped_scenarios_and_their_parameters():
    for name in SHIPPED:
        s = load_scenario(name)
        assert s.uio.enabled and s.detector.enabled and s.noise.gyro_sigma_deg_s == 0.05
        p = node_parameters(s)
        assert p['plant']['faults.publish_truth'] is True
        assert p['uio']['detector.k_sigma'] == p['detector']['detector.k_sigma'] == 4.0   # one set of thresholds
        assert p['uio']['detector.confirm_samples'] == p['detector']['detector.confirm_samples'] == 2
        assert p['detector']['detector.uio.sigma'] == pytest.approx([math.radians(0.05)] * 3 + [math.radians(0.01)] * 3)
    s = load_scenario('uio_pitch_gyro_bias')
    assert entries_of(node_parameters(s)['plant'], 'faults') == [
        {'type': 'bias', 'sensor': 2, 'start_s': 40.0, 'magnitude': pytest.approx(math.radians(0.3))}]
    assert load_scenario('uio_fault_free').duration_s == 600.0
    # the UIO starts from the scenario's initial state
    p = node_parameters(load_scenario('uio_two_faults', ['plant.initial_attitude_deg=[1.0,2.0,3.0]']))['uio']
    assert p['uio.known_initial_state'] and p['uio.initial_state'][3:] == pytest.approx(
        [math.radians(v) for v in (1, 2, 3)])


def test_a_run_without_the_layer_is_unchanged():
    p = node_parameters(load_scenario('step_response'))
    assert p['plant']['faults.count'] == 0 and p['plant']['faults.publish_truth'] is False


@pytest.mark.parametrize('override, field, needle', [
    ('faults.0.sensor=7', 'faults.0.sensor', 'outside 1..6'),
    ('faults.0.sensor=gyro_x', 'faults.0.sensor', 'unknown sensor channel'),
    ('faults.0.sensor=0', 'faults.0.sensor', '1-based'),
    ('faults.0.bias_deg_s=.nan', 'faults.0.bias_deg_s', 'finite'),
    ('faults.0.bias_deg_s=nan', 'faults.0.bias_deg_s', "valid number (got 'nan')"),
    ('faults.0.type=wobble', 'faults.0.type', "'intermittent' (got 'wobble')"),
    ('faults.0.start_s=-1', 'faults.0.start_s', 'greater than or equal to 0 (got -1)'),
    ('faults.0.end_s=10', 'faults.0.end_s', 'later than start_s'),
    ('faults.0.period_s=5', 'faults.0.period_s', 'not a field of a bias fault'),
    ('faults.0.sensor=4', 'faults.0.bias_deg_s', 'give bias_deg instead'),
    ('faults.0.sensor=angle_phi', 'faults.0.bias_deg_s', 'give bias_deg instead'),
    ('faults.0.type=intermittent', 'faults.0.period_s', 'needs period_s'),
    ('faults.0.type=stuck', 'faults.0.bias_deg_s', 'not a field of a stuck fault'),
    ('noise.gyro_sigma_deg_s=0', 'noise.gyro_sigma_deg_s', 'must be > 0'),
    ('uio.k_sigma=4', 'uio.k_sigma', 'unknown field'),
    ('detector.confirm_samples=0', 'detector.confirm_samples', 'greater than or equal to 1 (got 0)'),
])
def test_bad_fault_fields_give_one_line_naming_the_field(override, field, needle):
    with pytest.raises(ScenarioError, match='^scenario error: uio_pitch_gyro_bias.yaml: ') as err:
        load_scenario('uio_pitch_gyro_bias', [override])
    msg = str(err.value)
    assert '\n' not in msg and f': {field}:' in msg and needle in msg, msg


def test_wrong_unit_in_a_file_and_every_fault_type(tmp_path):
    f = tmp_path / 'bad.yaml'
    f.write_text('name: bad\nduration_s: 10\nfaults:\n  - {type: bias, sensor: 2, start_s: 1, bias_deg: 0.3}\n')
    with pytest.raises(ScenarioError, match=r'bad.yaml: faults.0.bias_deg: sensor 2 \(gyro_q\) measures '
                                            r'rad/s; give bias_deg_s instead'):
        load_scenario(str(f))
    f.write_text('name: ok\nduration_s: 10\nplant: {sensors: nine}\nfaults:\n'
                 '  - {type: drift, sensor: gyro_r, start_s: 1, drift_deg_s_per_s: 0.01}\n'
                 '  - {type: stuck, sensor: 5, start_s: 2, end_s: 4}\n'
                 '  - {type: noise, sensor: 1, start_s: 3, noise_sigma_deg_s: 0.2}\n'
                 '  - {type: intermittent, sensor: sum_phi_psi, start_s: 1, bias_deg: 0.5, period_s: 2, duty_cycle: 0.5}\n')
    s = load_scenario(str(f))
    faults = [fault_from_entry(e, sensor_suite('nine')) for e in entries_of(node_parameters(s)['plant'], 'faults')]
    assert [(x.kind, x.channel_name) for x in faults] == [
        ('drift', 'gyro_r'), ('stuck', 'angle_theta'), ('noise', 'gyro_p'), ('intermittent', 'sum_phi_psi')]
    assert faults[0].magnitude == pytest.approx(math.radians(0.01)) and faults[3].duty_cycle == 0.5


def test_the_plant_rejects_an_entry_outside_its_suite():
    with pytest.raises(FaultError, match='sensor: 9 is not a sensor'):
        fault_from_entry({'type': 'bias', 'sensor': 9, 'start_s': 0.0, 'magnitude': 0.1},
                         sensor_suite('six'))
    assert fault_from_entry({'type': 'bias', 'sensor': 4, 'start_s': 0.0, 'magnitude': 0.1},
                            sensor_suite('six')).channel_name == 'angle_phi'


def test_fault_is_a_live_command_kind_of_the_plant():
    assert KINDS['fault'].target == 'plant'
    cmd, spec = parse_command(json.dumps({'kind': 'fault', 'action': 'start', 'name': 'pb',
                                          'spec': {'type': 'bias', 'sensor': 2, 'bias_deg_s': 0.3}}))
    assert isinstance(spec, FaultSpec) and spec.start_s is None
    fault = spec.to_fault(sensor_suite('six'), start_s=12.3)
    assert (fault.channel_name, fault.start_s) == ('gyro_q', 12.3)
    assert fault.magnitude == pytest.approx(math.radians(0.3))
    for bad, needle in [({'type': 'bias', 'sensor': 2}, 'spec.bias_deg'),
                        ({'type': 'bias', 'sensor': 'gyro_q', 'bias_deg': 0.3}, 'give bias_deg_s'),
                        ({'type': 'bias', 'sensor': 2, 'bias_deg_s': 'nan'}, 'spec.bias_deg_s'),
                        ({'type': 'stuck', 'sensor': 2, 'extra': 1}, 'spec.extra')]:
        with pytest.raises(CommandError, match=needle):
            parse_command(json.dumps({'kind': 'fault', 'action': 'start', 'name': 'x', 'spec': bad}))
    # suite-dependent checks happen where the suite is known (the plant)
    with pytest.raises(ValueError, match='outside 1..6'):
        FaultSpec(type='bias', sensor=8, bias_deg=1.0).to_fault(sensor_suite('six'), start_s=0.0)
