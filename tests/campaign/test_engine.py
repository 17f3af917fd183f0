"""Running campaigns on a local Dask cluster: archive, table, resume, re-run, failures, retention.

Kept tiny (two cores shared by many test runs): core runs of the secure-estimation bias point
(about a second each) and graph runs of a 3 s scenario.
"""
import csv
import json
from pathlib import Path

import pytest

from spacecraft_nodes.campaign import CampaignError, load_campaign, run_campaign
from spacecraft_nodes.campaign.archive import metric_value
from spacecraft_nodes.cli import main

HERE = Path(__file__).parent


def _campaign(tmp_path, text, name='c.yaml'):
    path = tmp_path / name
    path.write_text(text)
    return path


CORE = """
name: core_bias
base: secure_estimation.sse_bias
runner: core
vary:
  grid: {magnitude: [0.05, 5.0]}
  list: [{suite: six, channel: gyro_q}]
metrics: [decoded_correct_fraction, channel_error_rms, predicted_isolable, no.such.path]
"""


def test_a_core_campaign_reproduces_the_layer_sweep_it_replaces(tmp_path):
    from spacecraft_nodes.secure_estimation.core.sweep import SSEBiasSweepConfig, SweepCase, sweep_sse_bias

    result = run_campaign(_campaign(tmp_path, CORE), tmp_path / 'out', jobs=2, progress=False)
    sweep = sweep_sse_bias(SSEBiasSweepConfig(cases=(SweepCase('six', 'gyro_q', (0.05, 5.0)),)))
    assert result.ok and result.executed == [0, 1]
    for row, ref in zip(result.rows, sweep.rows):
        assert row['magnitude'] == ref.magnitude
        assert row['decoded_correct_fraction'] == pytest.approx(ref.decoded_correct_fraction, abs=1e-12)
        assert row['channel_error_rms'] == pytest.approx(ref.channel_error_rms, rel=1e-6, abs=1e-12)
        assert row['predicted_isolable'] is True and row['no.such.path'] is None
    with open(result.table) as fh:
        table = list(csv.DictReader(fh))
    assert list(table[0]) == ['run', 'seed', 'status', 'error', 'magnitude', 'suite', 'channel',
                              'decoded_correct_fraction', 'channel_error_rms', 'predicted_isolable',
                              'no.such.path']
    assert [r['status'] for r in table] == ['ok', 'ok'] and table[1]['magnitude'] == '5.0'
    assert json.loads((tmp_path / 'out/runs/1/params.json').read_text())['magnitude'] == 5.0
    # complete runs are not run again; --rerun executes the named ones
    again = run_campaign(_campaign(tmp_path, CORE), tmp_path / 'out', jobs=1, progress=False,
                         rerun='1', figures=False)
    assert again.executed == [1] and again.rows == result.rows


def test_an_out_dir_of_another_campaign_and_a_bad_rerun_are_refused(tmp_path):
    run_campaign(_campaign(tmp_path, CORE.replace('[0.05, 5.0]', '[0.05]')), tmp_path / 'out', jobs=1,
                 progress=False, figures=False)
    with pytest.raises(CampaignError, match=r'holds the results of a different campaign'):
        run_campaign(_campaign(tmp_path, CORE), tmp_path / 'out', jobs=1, progress=False)
    with pytest.raises(CampaignError, match=r'--rerun: no run 9 \(the campaign has runs 0..1\)'):
        run_campaign(_campaign(tmp_path, CORE), tmp_path / 'other', rerun=[9], progress=False)
    assert not (tmp_path / 'other').exists()           # nothing was started


GRAPH = f"""
name: graph_small
base: {HERE / 'short_step.yaml'}
runner: in-process
seeds: [3, 4]
vary:
  grid: {{controller.natural_frequency_rad_s: [0.2]}}
metrics: [control.pitch.peak_deg, duration_s, samples]
retention: {{bags: thin}}
"""


def test_graph_runs_are_archived_resumed_and_thinned(tmp_path):
    out = tmp_path / 'out'
    result = run_campaign(_campaign(tmp_path, GRAPH), out, jobs=2, progress=False)
    assert result.ok, result.failures
    for row in result.rows:
        run_dir = out / 'runs' / str(row['run'])
        doc = json.loads((run_dir / 'analyze.json').read_text())
        assert doc['seed'] == row['seed'] and row['samples'] == 31 and row['duration_s'] == pytest.approx(3.0)
        assert row['control.pitch.peak_deg'] == metric_value(doc, 'control.pitch.peak_deg')
        scenario = (run_dir / 'scenario.yaml').read_text()
        assert 'natural_frequency_rad_s: 0.2' in scenario and f'seed: {row["seed"]}' in scenario
    # two seeds, two noise draws: different trajectories of one point
    assert result.rows[0]['control.pitch.peak_deg'] != result.rows[1]['control.pitch.peak_deg']
    # thin: the first seed of the point keeps its bag, the other seed's is dropped
    assert (out / 'runs/0/bag/metadata.yaml').is_file() and not (out / 'runs/1/bag').exists()
    assert [p.name for p in result.figures] == ['control.pitch.peak_deg.png', 'duration_s.png', 'samples.png']
    # a killed campaign: run 1 never finished (no run.json); resuming runs only that one
    (out / 'runs/1/run.json').unlink()
    again = run_campaign(_campaign(tmp_path, GRAPH), out, jobs=1, progress=False, figures=False)
    assert again.executed == [1] and again.ok
    assert again.rows[1]['control.pitch.peak_deg'] == pytest.approx(result.rows[1]['control.pitch.peak_deg'])


def test_failed_runs_are_listed_with_their_error_and_the_command_exits_1(tmp_path, capsys):
    path = _campaign(tmp_path, GRAPH.replace('retention', 'run_timeout_s: 0.01\nretention'))
    code = main(['campaign', str(path), '--out', str(tmp_path / 'out'), '--jobs', '1', '--no-figures'])
    out = capsys.readouterr().out
    assert code == 1
    assert 'FAILED run 0 (seed 3): the run took longer than run_timeout_s = 0.01 s' in out
    assert 're-run them with --rerun 0,1' in out
    failures = json.loads((tmp_path / 'out/failures.json').read_text())
    assert set(failures) == {'0', '1'}


def test_bad_input_exits_2_with_one_line(tmp_path, capsys):
    path = _campaign(tmp_path, 'name: c\nbase: step_response\nvary: {grid: {controller.damping_ratio: [x]}}')
    assert main(['campaign', str(path), '--out', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('campaign error: c: run 0: scenario error: step_response.yaml: controller.damping_ratio')
    assert '\n' not in err
    assert main(['campaign', 'sse_bias', '--rerun', '1,x']) == 2
    assert "--rerun: expected run indices like 17,42, got 'x'" in capsys.readouterr().err
    assert main(['campaign', str(path), '--jobs', '0', '--out', str(tmp_path / 'o')]) == 2
    assert load_campaign('sse_bias').runner == 'in-process'
