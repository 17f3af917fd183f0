"""``spacecraft sweep inertia`` runs its campaign and gives the core sweep's noise-free verdicts."""
import json

import numpy as np
import pytest

from spacecraft_nodes.cli import main
from spacecraft_nodes.fault_diagnosis import cli as fd_cli
from spacecraft_nodes.fault_diagnosis.core.robustness import InertiaSweepConfig, inertia_sweep


def test_sweep_inertia_through_its_campaign_matches_the_core_sweep(tmp_path, monkeypatch, capsys):
    campaign = tmp_path / 'inertia_small.yaml'
    campaign.write_text('name: inertia_small\nbase: fault_diagnosis.inertia\nrunner: core\n'
                        'vary: {grid: {delta: [-0.5, 0.4]}}\nmetrics: [spectral_radius]\n')
    monkeypatch.setattr(fd_cli, 'INERTIA_CAMPAIGN', str(campaign))
    code = main(['sweep', 'inertia', '--out', str(tmp_path / 'out'), '--jobs', '2'])
    out, err = capsys.readouterr()
    assert code == 0 and '-> PASS' in out, err
    doc = json.loads((tmp_path / 'out' / 'inertia_sweep.json').read_text())
    assert (tmp_path / 'out' / 'inertia_sweep.png').is_file()
    assert (tmp_path / 'out' / 'inertia_small' / 'runs' / '1' / 'run.json').is_file()
    core = inertia_sweep(InertiaSweepConfig(deltas=(-0.5, 0.4))).rows()
    assert [r['delta_pct'] for r in doc['rows']] == [-50.0, 40.0]
    for got, ref in zip(doc['rows'], core):
        # the noise-free quantities do not depend on the noise seed
        for key in ('spectral_radius', 'overshoot_pct', 'settling_time_s', 'worst_residual_over_mu_noise_free'):
            assert got[key] == pytest.approx(ref[key], rel=1e-9), key
        assert got['stable'] == ref['stable'] and got['settled'] == ref['settled']
    # the first delta shares the core sweep's noise seed (0): the noisy statistic agrees too
    assert doc['rows'][0]['worst_residual_over_mu'] == pytest.approx(core[0]['worst_residual_over_mu'], rel=1e-9)
    assert np.isfinite(doc['worst_residual_over_mu'])
