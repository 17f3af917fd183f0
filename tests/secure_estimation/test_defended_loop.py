"""The controller fed by the secure estimate: a rejected attack no longer steers the craft."""
from __future__ import annotations

import numpy as np
import pytest

from spacecraft_nodes.analysis import analyze
from spacecraft_nodes.bag import read_bag
from spacecraft_nodes.run.orchestrator import run_scenario
from spacecraft_nodes.scenario import ScenarioError, load_scenario


def _final_pitch_deg(bag):
    truth = read_bag(bag).get('/plant/state_truth')
    return float(np.rad2deg(truth.column('theta')[-1]))


def test_feeding_back_the_secure_estimate_defeats_a_rate_gyro_attack(tmp_path):
    runs = {}
    for name in ('sse_rate_gyro_attack', 'sse_rate_gyro_attack_defended'):
        res = run_scenario(load_scenario(name), tmp_path / name, in_process=True, log=lambda m: None)
        assert res.ok, res.error
        runs[name] = res.bag_dir
    undefended = _final_pitch_deg(runs['sse_rate_gyro_attack'])
    defended = _final_pitch_deg(runs['sse_rate_gyro_attack_defended'])
    # the PD law on the attacked gyro rotates the craft by -(2 zeta / w_n) * bias = -16 deg
    assert undefended == pytest.approx(-16.0, abs=1.0)
    assert abs(defended) < 0.1
    doc = analyze(runs['sse_rate_gyro_attack_defended'])
    assert doc['secure_estimation']['decoded_correct_fraction'] == 1.0


def test_secure_estimate_feedback_needs_the_estimator():
    with pytest.raises(ScenarioError, match='controller.state_source'):
        load_scenario('step_response', ['controller.state_source=secure_estimate'])
