"""`spacecraft report --quick`: one self-contained report with every reference item."""
import json
import re

import pytest

from spacecraft_nodes import cli
from spacecraft_nodes.report.reference import load_reference


@pytest.fixture(scope='module')
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp('report')
    assert cli.main(['report', '--quick', '--out', str(out)]) == 0
    return out, (out / 'report.md').read_text(), json.loads((out / 'report.json').read_text())


def test_every_reference_item_is_in_the_report_with_a_verdict_and_a_command(report):
    out, text, doc = report
    items = load_reference()
    assert set(doc['items']) == {i.id for i in items}
    for item in items:
        entry = doc['items'][item.id]
        assert f'`{item.id}`' in text
        assert entry['verdict'] in ('match', 'differs', 'not measured', 'drawn')
        assert entry['command']
    assert doc['protocol'] == 'quick'
    assert sum(doc['verdicts'].values()) == len(items)


def test_every_embedded_figure_exists_beside_the_report(report):
    out, text, doc = report
    embedded = re.findall(r'!\[[^\]]*\]\(([^)]+)\)', text)
    assert len(embedded) == sum(1 for i in doc['items'].values() if i['figure'])
    assert len(embedded) >= 10
    for rel in embedded:
        assert (out / rel).is_file() and (out / rel).stat().st_size > 1000


def test_known_values_and_verdicts(report):
    _, _, doc = report
    items = doc['items']
    assert items['spectral_radius']['verdict'] == 'match'
    assert items['observable_subsets_six']['measured'] == [[1, 4, 5, 6], [2, 4, 5, 6], [3, 4, 5, 6]]
    assert items['two_attacks_infeasible']['measured'] == 0
    assert items['zero_cost']['verdict'] == 'match'
    assert items['uio_rmse_deg_s']['measured'] == pytest.approx(0.05, rel=0.1)
    # r_a / K_p is 477 deg with the shipped r_a = 1 N m; the report's 2865 deg is r_a = 6 N m
    setpoint = items['pitch_setpoint_deg']
    assert setpoint['verdict'] == 'differs' and 'r_a = 6 N m' in setpoint['why']
    assert items['recovery_after_attack']['verdict'] == 'match'
    assert items['uio_all_scenarios']['verdict'] == 'match'


@pytest.mark.parametrize('argv, match', [
    (['--jobs', '0'], r'--jobs must be >= 1, got 0'),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, match):
    assert cli.main(['report', '--out', str(tmp_path / 'r'), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert re.search(match, err) and '\n' not in err


def test_an_out_path_that_is_a_file_is_exit_2(tmp_path, capsys):
    blocker = tmp_path / 'file'
    blocker.write_text('x')
    assert cli.main(['report', '--out', str(blocker / 'sub')]) == 2
    assert re.search(r'--out .*cannot create the directory', capsys.readouterr().err)
