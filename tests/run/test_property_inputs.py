"""Property: any scenario file and any ``--set`` overrides give exit 0 or 2, never a traceback,
and a run that starts leaves a readable bag with every tick."""
from __future__ import annotations

import contextlib
import io
import tempfile
from pathlib import Path

import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from spacecraft_nodes.bag import read_bag
from spacecraft_nodes.cli import main

text = st.text(alphabet=st.characters(blacklist_categories=('Cs',)), max_size=12)
scalars = st.one_of(st.none(), st.booleans(), st.integers(min_value=-2**70, max_value=2**70),
                    st.floats(allow_nan=True, allow_infinity=True), text)
values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=3) | st.dictionaries(text, inner, max_size=3),
                      max_leaves=8)
# times that are valid but short (at most 31 ticks), or invalid in every way
bad_numbers = st.sampled_from([0.0, -1.0, float('nan'), float('inf'), -float('inf'), 1e13, 1e-12, 1e308])
duration = st.one_of(st.floats(0.05, 1.5), bad_numbers, text, st.lists(scalars, max_size=2), st.none())
sample_time = st.one_of(st.sampled_from([0.05, 0.1, 0.5]), bad_numbers, text, st.booleans())
section = st.one_of(st.fixed_dictionaries({}, optional={
    'enabled': st.one_of(st.booleans(), values), 'gyro_sigma_deg_s': st.one_of(st.floats(0, 1), values),
    'sensors': st.one_of(st.sampled_from(['six', 'nine', 'compact']), values),
    'inertia_kg_m2': st.one_of(st.lists(st.floats(0.1, 100), min_size=3, max_size=3), values),
    'integration_substeps': st.one_of(st.integers(-3, 50), values)}), values)
scenario_event = st.one_of(st.fixed_dictionaries({'type': st.just('reference'), 't_s': st.one_of(st.floats(0, 2), values),
                                         'attitude_deg': st.one_of(st.lists(st.floats(-90, 90), min_size=3, max_size=3), values)}),
                  values)
scenario = st.fixed_dictionaries(
    {'name': st.one_of(st.text(alphabet=st.characters(blacklist_categories=('Cs',)), min_size=1, max_size=30), values),
     'duration_s': duration},
    optional={'sample_time_s': sample_time, 'seed': st.one_of(st.integers(-5, 2**64 + 5), values),
              'description': st.one_of(text, values), 'plant': section, 'noise': section,
              'controller': section, 'events': st.one_of(st.lists(scenario_event, max_size=3), values),
              'link': st.one_of(st.fixed_dictionaries({'uplink': section}), values),
              'unknown_field': values})
override_keys = st.sampled_from(['name', 'seed', 'duration_s', 'sample_time_s', 'noise.enabled', 'plant.sensors',
                                 'plant.inertia_kg_m2', 'plant.inertia_kg_m2.1', 'link.uplink.delay_ticks',
                                 'events.0.t_s', 'events.-1', 'events.99', 'controller.damping_ratio',
                                 'name.x', 'a..b', '', 'x.y.z'])
override_values = st.one_of(st.sampled_from(['nan', 'inf', '-inf', '1e308', '-1', '0', '[1, 2, 3]', '{a: 1}', '',
                                             '18446744073709551616', 'true', 'null', '0.5', '3', '[[[[', ': :']),
                            text)
overrides = st.one_of(st.just([]), st.lists(st.tuples(override_keys, override_values), max_size=3))
# mostly valid scenarios, so that runs start too (unicode names, extreme but valid values)
valid_scenario = st.fixed_dictionaries(
    {'name': st.text(alphabet=st.characters(blacklist_categories=('Cs',)), min_size=1, max_size=30),
     'duration_s': st.floats(0.05, 1.5), 'sample_time_s': st.sampled_from([0.05, 0.1, 0.5])},
    optional={'seed': st.integers(0, 2**63 - 1), 'description': text,
              'noise': st.fixed_dictionaries({'enabled': st.booleans(), 'gyro_sigma_deg_s': st.floats(0, 1e3)}),
              'plant': st.fixed_dictionaries({'initial_rate_deg_s': st.lists(st.floats(-1e3, 1e3), min_size=3, max_size=3),
                                              'integration_substeps': st.integers(1, 100)}),
              'events': st.lists(st.fixed_dictionaries({'type': st.just('reference'), 't_s': st.floats(0, 2),
                                                        'attitude_deg': st.lists(st.floats(-180, 180), min_size=3, max_size=3)}),
                                 max_size=2)})
file_content = st.one_of(valid_scenario.map(lambda d: yaml.safe_dump(d, allow_unicode=True).encode('utf-8')),
                         scenario.map(lambda d: yaml.safe_dump(d, allow_unicode=True).encode('utf-8')),
                         st.binary(max_size=200))


def _safe_overrides(pairs) -> list[str]:
    # a valid override of the run's length stays short: at most 31 ticks
    out = []
    for key, value in pairs:
        if key in ('duration_s', 'sample_time_s'):
            try:
                number = float(value)
            except ValueError:
                number = None
            if number is not None and number == number and 0.01 <= abs(number) <= 1e7:
                value = '0.5' if key == 'duration_s' else '0.1'
        out.append(f'{key}={value}')
    return out


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
@given(content=file_content, pairs=overrides)
def test_any_scenario_and_overrides_exit_0_or_2_and_a_started_run_leaves_a_readable_bag(content, pairs):
    with tempfile.TemporaryDirectory(prefix='prop_') as tmp:
        path = Path(tmp) / 'scenario.yaml'
        path.write_bytes(content)
        bag = Path(tmp) / 'bag'
        argv = ['run', str(path), '--in-process', '--bag', str(bag)]
        for item in _safe_overrides(pairs):
            argv += ['--set', item]
        # a real file: the executor enables faulthandler, which needs a file descriptor
        with open(Path(tmp) / 'stderr', 'w+') as err_file, contextlib.redirect_stderr(err_file), \
                contextlib.redirect_stdout(io.StringIO()):
            code = main(argv)
            err_file.seek(0)
            err = err_file.read()
        assert code in (0, 2), err
        event(f'exit {code}')
        assert 'Traceback' not in err and 'could not summarise' not in err, err
        if code == 2:
            assert len(err.strip().splitlines()) == 1, err
            assert not bag.exists()
        else:
            data = read_bag(bag)
            n_ticks = data.counts['/clock']
            assert n_ticks >= 1 and len(data.get('/plant/state_truth')) == n_ticks
