"""The reference table of the source report and the verdicts (spacecraft_nodes.report.reference)."""
import pytest

from spacecraft_nodes.report.measure import MEASUREMENTS, Measured
from spacecraft_nodes.report.reference import (ReferenceItem, ReferenceTableError, judge,
                                               load_reference)

# what the issue lists for the report, each by its id in the table
REQUIRED = {'spectral_radius', 'overshoot_pct', 'settling_s', 'uio_rmse_deg_s', 'uio_lock_samples',
            'inertia_no_false_alarm', 'observable_subsets_six', 'rate_attacks_decoded',
            'roll_angle_attack_fooled', 'nine_sensor_subsets', 'compact_suite', 'sync_time_s',
            'lc_threshold', 'zero_cost', 'residual_jump_decades', 'eps_detection_delay_s',
            'iss_linear', 'attacker_u_a_decays', 'recovery_after_attack', 'zoh_equals_tustin',
            'fault_matrix_full_column_rank', 'lc_sweep_figure'}


def test_the_shipped_table_covers_the_report_and_every_entry_has_a_measurement():
    items = load_reference()
    ids = [i.id for i in items]
    assert REQUIRED <= set(ids)
    assert len(ids) == len(set(ids))
    assert all(i.measure in MEASUREMENTS for i in items)
    assert all(i.where and i.quote for i in items)


@pytest.mark.parametrize('body, match', [
    ('items:\n  - {id: a, where: w, quote: q, check: close, measure: m, value: 1}\n',
     r'items\.0\.tolerance: check close needs a tolerance'),
    ('items:\n  - {id: a, where: w, quote: q, check: maybe, measure: m}\n',
     r"items\.0\.check: 'maybe' is not one of"),
    ('items:\n  - {id: a, where: w, quote: q, check: claim, measure: m, colour: red}\n',
     r'items\.0: unknown field\(s\) colour'),
    ('items:\n  - {id: a, quote: q, check: claim, measure: m}\n',
     r'items\.0\.where: required text field missing'),
    ('items: 3\n', r'expected a mapping with a list under items'),
    ('items:\n  - {id: a, where: w, quote: q, check: claim, measure: m}\n'
     '  - {id: a, where: w, quote: q, check: claim, measure: m}\n', r'duplicate id\(s\) a'),
])
def test_a_malformed_table_is_one_line_naming_the_entry(tmp_path, body, match):
    path = tmp_path / 'ref.yaml'
    path.write_text(body)
    with pytest.raises(ReferenceTableError, match=match) as err:
        load_reference(path)
    assert '\n' not in str(err.value)


def _item(**kw):
    return ReferenceItem(**{'id': 'x', 'where': 'w', 'quote': 'q', 'measure': 'm', **kw})


def test_close_within_and_beyond_the_tolerance_with_the_known_reason():
    item = _item(check='close', value=2.14, tolerance=0.1, why_if_differs='alpha is rounded')
    assert judge(item, Measured(2.229, '')).verdict == 'match'
    v = judge(item, Measured(2.5, ''))
    assert v.verdict == 'differs' and 'beyond ±0.1' in v.why and 'alpha is rounded' in v.why


def test_bounds_equality_claims_figures_and_missing_values():
    assert judge(_item(check='at_most', value=0.3), Measured(0.172, '')).verdict == 'match'
    assert judge(_item(check='at_most', value=0.3), Measured(0.31, '')).verdict == 'differs'
    assert judge(_item(check='at_least', value=0.999), Measured(1.0, '')).verdict == 'match'
    assert judge(_item(check='at_least', value=0.999), Measured(float('nan'), '')).verdict == \
        'differs'
    subsets = [[1, 4, 5, 6], [2, 4, 5, 6]]
    assert judge(_item(check='equal', value=subsets), Measured([(1, 4, 5, 6), (2, 4, 5, 6)], '')
                 ).verdict == 'match'
    assert judge(_item(check='equal', value=36), Measured(35, '')).verdict == 'differs'
    assert judge(_item(check='claim', value=True), Measured(False, '')).verdict == 'differs'
    assert judge(_item(check='figure'), Measured(True, 'drawn', figure='f.png')).verdict == 'drawn'
    missing = judge(_item(check='claim', value=True), Measured(None, '', 'no attack end'))
    assert (missing.verdict, missing.why) == ('not measured', 'no attack end')


def test_the_reference_value_is_shown_as_the_report_states_it():
    assert _item(check='close', value=0.051, tolerance=0.004, unit='deg/s').shown() == \
        '≈ 0.051 ± 0.004 deg/s'
    assert _item(check='at_most', value=0.3, unit='s').shown() == '≤ 0.3 s'
    assert _item(check='equal', value=[[1, 4], [2, 4]]).shown() == '{1,4}, {2,4}'


def test_the_graph_section_summarises_the_campaign_rows():
    from spacecraft_nodes.report.graph_runs import graph_markdown

    assert graph_markdown(None) == []
    assert 'Not run: no engine.' in graph_markdown({'error': 'no engine'})
    rows = [{'run': i, 'seed': i + 1, 'status': 'ok', 'error': None,
             'fault_diagnosis.channels.gyro_q.reconstruction_rmse': v}
            for i, v in enumerate((0.048, 0.052))]
    text = '\n'.join(graph_markdown({'dir': 'out/campaign', 'rows': rows, 'failures': []}))
    assert '| run | seed | status | reconstruction_rmse |' in text
    assert 'reconstruction_rmse`: mean 0.05, range 0.048..0.052 over 2 runs' in text
