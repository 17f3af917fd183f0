"""The campaign file: strict validation with one-line errors, and its pure expansion into runs."""
import itertools

import numpy as np
import pytest

from spacecraft_nodes.campaign import CampaignError, expand, load_campaign, shipped_campaigns
from spacecraft_nodes.campaign.archive import check_run, metric_value, scenario_overrides
from spacecraft_nodes.scenario import load_scenario


def _write(tmp_path, text, name='c.yaml'):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_grid_list_and_random_axes_multiply_and_every_point_runs_once_per_seed(tmp_path):
    spec = load_campaign(_write(tmp_path, """
name: axes
base: step_response
seeds: {first: 5, count: 3}
seed: 11
vary:
  grid: {controller.damping_ratio: [0.7, 0.8], controller.natural_frequency_rad_s: [0.1, 0.2, 0.3]}
  list: [{noise.enabled: false}, {noise.enabled: true, noise.gyro_sigma_deg_s: 0.1}]
  random: {count: 4, params: {plant.inertia_kg_m2.0: {uniform: [9.0, 11.0]}}}
"""))
    runs = expand(spec)
    assert len(runs) == 2 * 3 * 2 * 4 * 3 == spec.run_count()
    assert [r.index for r in runs] == list(range(len(runs)))
    assert [r.seed for r in runs[:6]] == [5, 6, 7, 5, 6, 7]
    # the seeds of one point are consecutive and share its overrides
    for point, group in itertools.groupby(runs, key=lambda r: r.point):
        group = list(group)
        assert [r.seed for r in group] == [5, 6, 7]
        assert all(r.overrides == group[0].overrides for r in group)
        assert [r.first_seed for r in group] == [True, False, False]
    grid = {(r.overrides['controller.damping_ratio'], r.overrides['controller.natural_frequency_rad_s'])
            for r in runs}
    assert grid == set(itertools.product([0.7, 0.8], [0.1, 0.2, 0.3]))
    assert {r.overrides.get('noise.gyro_sigma_deg_s') for r in runs} == {None, 0.1}
    draws = [r.overrides['plant.inertia_kg_m2.0'] for r in runs]
    assert all(9.0 <= d < 11.0 for d in draws)
    # the draws are numpy's default_rng(campaign seed), reused for every grid and list point
    expected = np.random.default_rng(11).uniform(9.0, 11.0, size=4)
    assert sorted(set(draws)) == pytest.approx(sorted(expected))
    assert expand(spec) == runs                                     # pure
    assert spec.param_names() == ['controller.damping_ratio', 'controller.natural_frequency_rad_s',
                                  'noise.enabled', 'noise.gyro_sigma_deg_s', 'plant.inertia_kg_m2.0']


def test_overrides_reach_the_scenario_with_their_types():
    overrides = {'controller.damping_ratio': 0.5, 'noise.enabled': False, 'link.uplink.delay_ticks': 2,
                 'plant.sensors': 'nine', 'noise.angle_sigma_deg': 1e-8}
    s = load_scenario('step_response', scenario_overrides(overrides), 3)
    assert (s.controller.damping_ratio, s.noise.enabled, s.link.uplink.delay_ticks, s.plant.sensors,
            s.noise.angle_sigma_deg, s.seed) == (0.5, False, 2, 'nine', 1e-8, 3)


@pytest.mark.parametrize('body, match', [
    ('base: step_response\nseeds: {count: 0}', r'campaign error: c.yaml: seeds.*greater than or equal to 1'),
    ('base: step_response\nrunner: threads', r"campaign error: c.yaml: runner: Input should be 'in-process'"),
    ('base: step_response\nvary: {grid: {a: []}}', r'campaign error: c.yaml: vary.grid.a: List should have at least 1'),
    ('base: step_response\nvary: {grid: {a: [1]}, list: [{a: 2}]}', r'a is varied by both grid and list'),
    ('base: step_response\nvary: {random: {count: 2, params: {a: {uniform: [2, 1]}}}}', r'low < high'),
    ('base: step_response\nseeds: [1, 1]', r'a seed is listed twice'),
    ('base: step_response\nretention: {bags: some}', r"retention.bags: Input should be 'keep', 'thin' or 'drop'"),
    ('base: step_response\nmetric: [a]', r'campaign error: c.yaml: metric: unknown field'),
    ('base: step_response\nseeds: {count: 100000}\nvary: {grid: {a: [1, 2]}}', r'more than 100000; split it'),
    ('base: step_response\nmetrics: [seed]', r"metrics: 'seed' would be a second column"),
    ('base: [', r'campaign error: c.yaml: line 2: not valid YAML'),
])
def test_bad_campaign_files_fail_with_one_line_naming_the_field(tmp_path, body, match):
    with pytest.raises(CampaignError, match=match) as info:
        load_campaign(_write(tmp_path, 'name: c\n' + body))
    assert '\n' not in str(info.value)


def test_an_unknown_campaign_names_the_shipped_ones():
    with pytest.raises(CampaignError, match=r'no shipped campaign of that name \(shipped: .*sse_bias'):
        load_campaign('no_such_campaign')


def test_a_bad_override_is_found_before_any_run(tmp_path):
    spec = load_campaign(_write(tmp_path, 'name: c\nbase: step_response\nvary: {grid: {controller.damping_ratio: [0.5, two]}}'))
    check_run(spec, expand(spec)[0])
    with pytest.raises(CampaignError, match=r'run 1: scenario error: step_response.yaml: controller.damping_ratio'):
        check_run(spec, expand(spec)[1])


def test_core_parameters_are_checked_by_the_experiment(tmp_path):
    spec = load_campaign(_write(tmp_path, 'name: c\nbase: encoding.epsilon\nrunner: core\nvary: {grid: {epsilon: [0.1]}}'))
    with pytest.raises(CampaignError, match=r'campaign error: encoding.epsilon: eps: Field required'):
        check_run(spec, expand(spec)[0])
    spec = load_campaign(_write(tmp_path, 'name: c\nbase: encoding.nothing\nrunner: core'))
    with pytest.raises(CampaignError, match=r'unknown core experiment .encoding.nothing.'):
        check_run(spec, expand(spec)[0])


def test_a_relative_base_is_found_beside_the_campaign_file(tmp_path):
    (tmp_path / 'mine.yaml').write_text('name: mine\nduration_s: 1.0\n')
    spec = load_campaign(_write(tmp_path, 'name: c\nbase: mine.yaml'))
    check_run(spec, expand(spec)[0])
    assert spec.base_ref() == str(tmp_path / 'mine.yaml')


def test_metric_paths_reach_into_mappings_and_lists():
    doc = {'a': {'b': [{'c': 1.5}, {'c': None}]}, 'n': 3}
    assert metric_value(doc, 'a.b.0.c') == 1.5
    assert metric_value(doc, 'n') == 3
    assert metric_value(doc, 'a.b.1.c') is None
    assert metric_value(doc, 'a.b.7.c') is None and metric_value(doc, 'a.x') is None


def test_every_shipped_campaign_loads_and_its_runs_are_valid():
    names = shipped_campaigns()
    assert names
    for name in names:
        spec = load_campaign(name)
        runs = expand(spec)
        assert len(runs) == spec.run_count() > 0
        for point in {r.point: r for r in runs}.values():
            check_run(spec, point)


@pytest.mark.parametrize('body, match', [
    ('vary: {random: {count: 2, params: {a: {gauss: [0, 1]}}}}', r'vary.random.params.a: expected one of \{uniform'),
    ('vary: {random: {count: 2, params: {a: {normal: [0, 0]}}}}', r'vary.random.params.a: .*sigma > 0'),
    ('seeds: [1, -2]', r'campaign error: c.yaml: seeds.1: Input should be greater than or equal to 0'),
])
def test_distribution_and_seed_errors_name_the_field(tmp_path, body, match):
    with pytest.raises(CampaignError, match=match):
        load_campaign(_write(tmp_path, 'name: c\nbase: step_response\n' + body))
