"""The campaign figures' statistics: mean over seeds and the 95 % confidence band of the mean."""
import math

import pytest

from spacecraft_nodes.campaign.figures import numeric_axis, seed_statistics


def _rows():
    rows = []
    for k, (a, values) in enumerate([(0.1, [1.0, 2.0, 3.0]), (0.2, [5.0, None, 7.0])]):
        for j, v in enumerate(values):
            rows.append({'run': 3 * k + j, 'seed': j, 'status': 'ok', 'a': a, 'b': 'x', 'm': v})
    rows.append({'run': 6, 'seed': 0, 'status': 'failed', 'a': 0.3, 'b': 'x', 'm': 100.0})
    return rows


def test_the_band_is_the_student_t_interval_of_the_mean_over_the_points_seeds():
    stats = seed_statistics(_rows(), ['a', 'b'], 'm')
    assert [s['point'] for s in stats] == [{'a': 0.1, 'b': 'x'}, {'a': 0.2, 'b': 'x'}, {'a': 0.3, 'b': 'x'}]
    first, second, failed = stats
    # 1, 2, 3: mean 2, s = 1, t_{0.975, 2} = 4.302652729911275 (tables)
    half = 4.302652729911275 / math.sqrt(3)
    assert (first['n'], first['mean']) == (3, pytest.approx(2.0))
    assert (first['low'], first['high']) == (pytest.approx(2.0 - half), pytest.approx(2.0 + half))
    # a missing value does not count; 5, 7: s = sqrt(2), t_{0.975, 1} = 12.706204736174698
    half = 12.706204736174698 * math.sqrt(2) / math.sqrt(2)
    assert (second['n'], second['mean'], second['high']) == (2, pytest.approx(6.0), pytest.approx(6.0 + half))
    # a failed run's metric is not a sample
    assert failed['n'] == 0 and math.isnan(failed['mean'])


def test_the_x_axis_is_the_first_numeric_varied_key():
    rows = _rows()
    assert numeric_axis(rows, ['b', 'a']) == 'a'
    assert numeric_axis(rows, ['b']) is None
    assert numeric_axis([{'a': True}, {'a': False}], ['a']) is None
