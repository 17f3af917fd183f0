import subprocess
import sys

import pytest

from spacecraft_nodes.scenario import ScenarioError, load_scenario, node_parameters, shipped_scenarios


def test_shipped_scenarios_validate():
    assert 'step_response' in shipped_scenarios()
    for name in shipped_scenarios():
        s = load_scenario(name)
        assert s.n_ticks > 1


def test_overrides_and_seed():
    s = load_scenario('step_response', ['link.uplink.delay_ticks=3', 'events.0.t_s=5', 'noise.enabled=true'], seed=9)
    assert s.link.uplink.delay_ticks == 3 and s.events[0].t_s == 5 and s.noise.enabled and s.seed == 9
    p = node_parameters(s)
    assert p['network']['link.uplink.delay_ticks'] == 3 and p['plant']['seed'] == 9


@pytest.mark.parametrize('override, field', [
    ('link.uplink.delay_ticks=two', 'link.uplink.delay_ticks'),
    ('plant.bogus=1', 'plant.bogus'),
    ('noise.gyro_sigma_deg_s=-1', 'noise.gyro_sigma_deg_s'),
    ('plant.inertia_kg_m2=[1,2]', 'plant.inertia_kg_m2'),
    ('duration_s=.nan', 'duration_s'),
    ('events.7.t_s=1', 'events'),
])
def test_bad_fields_give_one_line_naming_the_field(override, field):
    with pytest.raises(ScenarioError, match='^scenario error: ') as err:
        load_scenario('step_response', [override])
    msg = str(err.value)
    assert '\n' not in msg and field in msg and msg.startswith('scenario error:')


def test_bad_yaml_file(tmp_path):
    f = tmp_path / 'broken.yaml'
    f.write_text('name: [unclosed\n')
    with pytest.raises(ScenarioError, match='not valid YAML'):
        load_scenario(str(f))


@pytest.mark.parametrize('args, needle', [
    (['run', 'no_such_scenario'], 'no_such_scenario'),
    (['run', 'step_response', '--set', 'link.uplink.drop_probability=abc'], 'link.uplink.drop_probability'),
    (['run', 'step_response', '--set', 'nonsense'], 'key=value'),
    (['analyze', '/nonexistent/bag'], 'not a rosbag2 directory'),
])
def test_cli_bad_input_exits_2_without_traceback(args, needle):
    proc = subprocess.run([sys.executable, '-m', 'spacecraft_nodes.cli', *args], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2
    assert needle in proc.stderr and 'Traceback' not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
