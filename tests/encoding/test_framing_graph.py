"""Framed link through the node graph: F samples per lockstep tick, the same results.

``link.frame_samples = 10``: one tick carries ten link samples, every recorded message keeps its
own sample's stamp, the graph reproduces the framed numpy reference loop, and the layer's claims
read from the bag match the unframed loop's (tolerances of tests/encoding/core/test_framing.py:
alarm and detection delay within half a link period, residual jump within 0.1 decade, sync
error within 1e-9 relative).
"""
from __future__ import annotations

import numpy as np
import pytest

from spacecraft_nodes.analysis import analyze_run
from spacecraft_nodes.bag import read_bag
from spacecraft_nodes.graph.contract import load_contract
from spacecraft_nodes.graph.frame_packing import unpack
from spacecraft_nodes.graph.messages import stamp_ns
from spacecraft_nodes.live.observer import WATCH_QOS, Observer, watch
from spacecraft_nodes.encoding.core.continuous_loop import simulate_continuous_loop
from spacecraft_nodes.encoding.core.metrics import residual_jump_decades
from spacecraft_nodes.encoding.scenario import loop_config
from spacecraft_nodes.run.orchestrator import run_scenario
from spacecraft_nodes.scenario import ScenarioError, load_scenario
from tests.bag_messages import data_messages_by_topic

T_ATTACK = 1.8
FRAME = 10
ATTACK = ['encoding.start_s=1.5', 'encoding_detector.calibration_window_s=0.2', 'duration_s=2.3',
          f'stealthy_attack.start_s={T_ATTACK}']
HALF_PERIOD_S = 0.5e-3
UNFRAMED = ATTACK + ['link.frame_samples=1']   # the scenario ships framed


@pytest.fixture(scope='module')
def framed(tmp_path_factory):
    s = load_scenario('stealthy_attack_encoded', ATTACK + [f'link.frame_samples={FRAME}'])
    res = run_scenario(s, tmp_path_factory.mktemp('framed') / 'bag', in_process=True,
                       log=lambda m: None)
    assert res.ok, res.error
    run = read_bag(res.bag_dir)
    return s, res, run, analyze_run(run)


def test_every_sample_is_recorded_with_its_own_stamp(framed):
    s, res, run, _ = framed
    assert s.n_frames == (s.n_ticks - 1) // FRAME + 1 and res.ticks == s.n_ticks
    t = np.arange(s.n_ticks) * s.sample_time_s
    for topic in ('/plant/state_truth', '/controller/residual', '/controller/torque_cmd',
                  '/encoding_detector/alarm', '/network/stealthy_attack'):
        np.testing.assert_allclose(run.get(topic).stamp_s, t, rtol=0, atol=1e-9, err_msg=topic)


def test_graph_equals_the_framed_core_loop(framed):
    s, _, run, _ = framed
    ref = simulate_continuous_loop(loop_config(s))
    tol = dict(rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(run.get('/plant/state_truth').values, ref.x, **tol)
    np.testing.assert_allclose(run.get('/controller/estimate').values[:, :6], ref.x_hat, **tol)
    np.testing.assert_allclose(run.get('/controller/residual').column('residual'), ref.residual, **tol)
    np.testing.assert_allclose(run.get('/controller/torque_cmd').values, ref.u_tx, **tol)
    np.testing.assert_allclose(run.get('/plant/torque_applied').values, ref.u_rx[:-1], **tol)
    np.testing.assert_array_equal(run.get('/encoding_detector/alarm').column('alarm') > 0.5, ref.alarm)


def test_results_match_the_unframed_loop(framed):
    s, _, _, doc = framed
    unframed = simulate_continuous_loop(loop_config(load_scenario('stealthy_attack_encoded', UNFRAMED)))
    enc = doc['encoding']
    assert enc['detection_delay_s'] == pytest.approx(1e-3, abs=HALF_PERIOD_S)
    assert abs(doc['alarms']['encoding_detector'][0] - float(unframed.alarm_time_s)) < HALF_PERIOD_S
    jump = residual_jump_decades(unframed.t, unframed.residual, T_ATTACK, y=unframed.y)
    assert abs(enc['residual_jump_decades'] - jump) < 0.1
    one = load_scenario('stealthy_attack_encoded', UNFRAMED)
    ref_sync = simulate_continuous_loop(loop_config(one))
    from spacecraft_nodes.encoding.core.metrics import sync_error_at_0_3s

    assert enc['sync_error_at_0_3s'] == pytest.approx(
        sync_error_at_0_3s(ref_sync.t, ref_sync.xi, ref_sync.xi_hat), rel=1e-9)


@pytest.mark.parametrize('overrides, problem', [
    (['link.frame_samples=7'], 'not a whole number of 7-sample frames'),
    (['link.frame_samples=10', 'link.security.enabled=true'], 'not supported with link.security'),
    (['link.frame_samples=0'], 'greater than or equal to 1'),
])
def test_bad_frame_lengths_give_one_line_naming_the_field(overrides, problem):
    with pytest.raises(ScenarioError) as err:
        load_scenario('stealthy_attack_encoded', overrides)
    msg = str(err.value)
    assert '\n' not in msg and '.yaml: link.frame_samples: ' in msg and problem in msg, msg


def test_multiprocess_framed_run_matches_the_framed_core_loop(tmp_path):
    """Separate processes: the run is still the framed reference loop, and records what the
    in-process run records, message for message (each node takes a frame's samples in one
    callback, so no process's timing decides what another sees first)."""
    s = load_scenario('stealthy_attack_encoded', ['encoding.start_s=0.1', 'duration_s=0.4',
                                                  'encoding_detector.calibration_window_s=0.1',
                                                  'stealthy_attack.start_s=0.3',
                                                  f'link.frame_samples={FRAME}'])
    multi = run_scenario(s, tmp_path / 'multi', log=lambda m: None)
    assert multi.ok, multi.error
    single = run_scenario(s, tmp_path / 'single', in_process=True, log=lambda m: None)
    assert single.ok, single.error
    recorded = data_messages_by_topic(multi.bag_dir)
    assert recorded == data_messages_by_topic(single.bag_dir)
    assert len(recorded['/network/link_stats']) == s.n_ticks
    run = read_bag(multi.bag_dir)
    ref = simulate_continuous_loop(loop_config(s))
    tol = dict(rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(run.get('/plant/state_truth').values, ref.x, **tol)
    np.testing.assert_allclose(run.get('/controller/residual').column('residual'), ref.residual, **tol)
    np.testing.assert_allclose(run.get('/plant/torque_applied').values, ref.u_rx[:-1], **tol)
    np.testing.assert_array_equal(run.get('/encoding_detector/alarm').column('alarm') > 0.5, ref.alarm)
    assert len(run.get('/network/stealthy_attack').stamp_s) == s.n_ticks


def test_replaying_a_framed_run_gives_the_detector_the_same_samples(framed, tmp_path):
    """``spacecraft replay`` of a framed bag: the driver re-publishes each tick's recorded samples,
    and the detector, alone, raises the alarms of the recorded run, sample for sample."""
    from spacecraft_nodes.run.replay import replay_bag

    s, res, run, _ = framed
    again = replay_bag(res.bag_dir, tmp_path / 'replay', roles=['encoding_detector'], log=lambda m: None)
    assert again.ok, again.error
    assert again.ticks == s.n_ticks
    replayed = read_bag(again.bag_dir)
    for topic in ('/controller/residual', '/encoding_detector/alarm'):
        np.testing.assert_array_equal(replayed.get(topic).stamp_s, run.get(topic).stamp_s, err_msg=topic)
        np.testing.assert_array_equal(replayed.get(topic).values, run.get(topic).values, err_msg=topic)
    assert replayed.get('/encoding_detector/alarm').column('alarm').max() > 0.5   # the attack is seen


class _FramesWatch(Observer):
    """Counts what travels on /plant/measurement: plain messages, frames messages and their sizes,
    and what :func:`watch` hands on."""

    def __init__(self):
        super().__init__()
        self.plain = 0
        self.frame_sizes: list[int] = []
        self.watched_ns: list[int] = []

    def subscribe(self, node, topics) -> None:
        from sensor_msgs.msg import JointState
        from std_msgs.msg import UInt8MultiArray

        node.create_subscription(JointState, '/plant/measurement', self._plain, WATCH_QOS)
        node.create_subscription(UInt8MultiArray, '/plant/measurement/frames',
                                 lambda raw: self.frame_sizes.append(len(unpack(raw))), WATCH_QOS, raw=True)
        spec = load_contract().topic('/plant/measurement')
        watch(node, spec, lambda msg: self.watched_ns.append(stamp_ns(msg.header.stamp)))

    def _plain(self, msg) -> None:
        self.plain += 1


def test_a_frame_travels_as_one_message_per_topic_and_watchers_see_every_sample(tmp_path):
    s = load_scenario('stealthy_attack_encoded', ['duration_s=0.2', f'link.frame_samples={FRAME}'])
    seen = _FramesWatch()
    res = run_scenario(s, tmp_path / 'bag', in_process=True, realtime=0.2, log=lambda m: None, observer=seen)
    assert res.ok, res.error
    assert seen.plain == 0
    # best effort: a watcher may miss some, but every frames message holds one frame's samples
    assert len(seen.frame_sizes) > s.n_frames // 2, seen.frame_sizes
    assert set(seen.frame_sizes) <= {1, FRAME} and FRAME in seen.frame_sizes
    step = round(s.sample_time_s * 1e9)
    assert len(seen.watched_ns) > s.n_ticks // 2 and seen.watched_ns == sorted(seen.watched_ns)
    assert all(t % step == 0 for t in seen.watched_ns)
    # the bag holds the samples themselves, under the topic's own name and type
    run = read_bag(res.bag_dir)
    assert len(run.get('/plant/measurement').stamp_s) == s.n_ticks
