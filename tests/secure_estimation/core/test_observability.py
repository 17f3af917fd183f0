"""Observability over sensor subsets: six, nine and compact suites."""
import json
from itertools import combinations

import numpy as np
import pytest

from spacecraft_nodes.core.model import AttitudeModel
from spacecraft_nodes.secure_estimation.core.observability import (
    ObservabilityError, analyze_observability, analyze_suite_observability, attack_is_isolable,
    is_observable, observability_rank, observable_subsets, obsv, sensor_groups)
from spacecraft_nodes.core.sensors import SENSOR_SUITES, sensor_suite

A_D = AttitudeModel().A_d


def test_obsv_stacks_powers_of_A():
    C = sensor_suite('six').C[[3]]
    O = obsv(A_D, C)
    assert O.shape == (6, 6)
    for i in range(6):
        np.testing.assert_allclose(O[i], C[0] @ np.linalg.matrix_power(A_D, i))


def test_angles_observe_everything_rates_alone_do_not():
    C = sensor_suite('six').C
    assert is_observable(A_D, C)
    assert is_observable(A_D, C[3:])          # rates follow from differenced angles
    assert not is_observable(A_D, C[:3])      # angles need an integration constant
    assert observability_rank(A_D, C[:3]) == 3


def test_six_sensors_only_three_four_sensor_subsets_observable_and_theorem1_fails():
    report = analyze_suite_observability('six', attacks=1)
    assert len(report.level2) == 15
    assert report.observable_level2 == ((1, 4, 5, 6), (2, 4, 5, 6), (3, 4, 5, 6))
    assert report.observable_level1 == ((1, 2, 4, 5, 6), (1, 3, 4, 5, 6), (2, 3, 4, 5, 6))
    assert not report.theorem1_holds
    assert report.isolable_sensors == (1, 2, 3)
    assert report.blind_sensors == (4, 5, 6)


def test_six_sensors_two_attacks_infeasible():
    report = analyze_suite_observability('six', attacks=2)
    assert not report.theorem1_holds
    assert report.observable_level2 == ()
    assert report.candidates == ()
    assert report.isolable_sensors == ()


def test_nine_sensors_all_36_seven_sensor_subsets_observable_and_one_attack_feasible():
    report = analyze_suite_observability('nine', attacks=1)
    assert len(report.level2) == 36
    assert all(s.observable for s in report.level2)
    assert len(report.observable_level1) == 9
    assert report.theorem1_holds
    assert report.isolable_sensors == tuple(range(1, 10))
    assert report.blind_sensors == ()
    assert not analyze_suite_observability('nine', attacks=2).theorem1_holds


def test_compact_suite_meets_the_rank_condition_without_extra_sensors():
    suite = sensor_suite('compact')
    assert suite.C.shape == (6, 6)
    report = analyze_suite_observability(suite, attacks=1)
    assert len(report.level2) == 15 and all(s.observable for s in report.level2)
    assert report.theorem1_holds
    assert report.isolable_sensors == tuple(range(1, 7))
    # rate and angle share every channel, and one sample still fixes the full state
    assert np.all(np.abs(suite.C[:, :3]).sum(axis=1) > 0)
    assert np.all(np.abs(suite.C[:, 3:]).sum(axis=1) > 0)
    assert abs(np.linalg.det(suite.C)) > 1e-6
    assert suite.units == ('rad',) * 6


def test_six_and_nine_suites_unchanged():
    np.testing.assert_array_equal(sensor_suite('six').C, np.eye(6))
    nine = sensor_suite('nine').C
    np.testing.assert_array_equal(nine[:6], np.eye(6))
    np.testing.assert_array_equal(nine[6:, 3:], [[1, 1, 0], [0, 1, 1], [1, 0, 1]])
    assert set(SENSOR_SUITES) >= {'six', 'nine', 'compact'}


@pytest.mark.parametrize('name', ['six', 'nine', 'compact'])
def test_pbh_explanation_only_the_angle_block_matters(name):
    """(A_d, C_J) observable iff the angle columns of C_J have rank 3 (sensors.py docstring)."""
    C = sensor_suite(name).C
    for size in range(1, C.shape[0] + 1):
        for J in combinations(range(C.shape[0]), size):
            rows = C[list(J)]
            assert is_observable(A_D, rows) == (np.linalg.matrix_rank(rows[:, 3:]) == 3)


def test_grouped_rows_count_as_one_sensor():
    C = sensor_suite('six').C
    groups = [(0, 1, 2), (3,), (4,), (5,)]            # one gyro package, three angle sensors
    report = analyze_observability(A_D, C, 1, groups=groups,
                                   sensor_names=['imu', 'phi', 'theta', 'psi'])
    assert report.n_sensors == 4
    assert report.observable_level1 == ((2, 3, 4),)      # only dropping the gyro package works
    assert report.observable_level2 == ()                # losing any angle sensor is fatal
    assert report.isolable_sensors == ()
    assert observable_subsets(A_D, C, 3, groups=groups) == [(1, 2, 3)]


def test_isolability_rule_directly():
    checked = {(2, 3): [(2,), (3,)], (1, 3): [(3,)], (1, 2): [(2,)]}
    assert attack_is_isolable((1,), checked)
    # (I2) fails: the contaminated candidate (1, 2) is only cross-checked by the attacked (1,)
    assert not attack_is_isolable((1,), {**checked, (1, 2): [(1,)]})
    # (I1) fails: every candidate uses sensor 2
    assert not attack_is_isolable((2,), {(2, 3): [(2,)], (1, 2): [(2,)]})


def test_report_is_printable_and_json_with_one_based_sensors():
    report = analyze_suite_observability('six', attacks=1)
    data = json.loads(report.to_json())
    assert data['observable_level2'] == [[1, 4, 5, 6], [2, 4, 5, 6], [3, 4, 5, 6]]
    assert data['theorem1_holds'] is False
    assert data['level2'][0] == {'sensors': [1, 2, 3, 4], 'rank': 4, 'observable': False}
    text = report.to_text()
    assert '3 of 15 observable: {1,4,5,6} {2,4,5,6} {3,4,5,6}' in text
    assert 'FAILS' in text and 'blind sensors' in text


@pytest.mark.parametrize('kwargs, message', [
    (dict(A=np.ones((2, 3)), C=np.eye(3)), 'square'),
    (dict(A=np.eye(3), C=np.eye(2)), 'column per state'),
    (dict(A=np.full((2, 2), np.nan), C=np.eye(2)), 'finite'),
])
def test_bad_matrices_are_explained(kwargs, message):
    with pytest.raises(ObservabilityError, match=message):
        analyze_observability(kwargs['A'], kwargs['C'])


@pytest.mark.parametrize('attacks', [-1, 6, 1.5, True])
def test_bad_attack_budget(attacks):
    with pytest.raises(ObservabilityError, match='attack budget'):
        analyze_observability(A_D, np.eye(6), attacks)


def test_bad_groups_and_names():
    with pytest.raises(ObservabilityError, match='more than one sensor'):
        sensor_groups(3, [(0, 1), (1, 2)])
    with pytest.raises(ObservabilityError, match='belong to no sensor'):
        sensor_groups(3, [(0,), (1,)])
    with pytest.raises(ObservabilityError, match='uses row 5'):
        sensor_groups(3, [(0, 1, 5)])
    with pytest.raises(ObservabilityError, match='2 sensor names'):
        analyze_observability(A_D, np.eye(6), 1, sensor_names=['a', 'b'])
