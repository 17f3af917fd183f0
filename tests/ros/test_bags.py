"""Bags as ROS tools expect them: distro in the metadata, /rosout beside the data, topic selection
like ``ros2 bag record``, unique names, ``analyze SCENARIO`` and ``compare`` of any two runs."""
from __future__ import annotations

import os
import time

import pytest
import yaml

from spacecraft_nodes import cli
from spacecraft_nodes.bag import bags_of, default_bag_dir, newest_bag, read_bag, resolve_bag
from spacecraft_nodes.errors import BagError
from spacecraft_nodes.run.orchestrator import run_scenario
from spacecraft_nodes.run.recorder import ROS_DISTRO, ROSOUT, TopicSelection
from spacecraft_nodes.scenario import load_scenario


def _run(path, overrides=(), selection=None, scenario='step_response'):
    res = run_scenario(load_scenario(scenario, ['duration_s=1', *overrides]), path, in_process=True,
                       log=lambda m: None, selection=selection)
    assert res.ok, res.error
    return res


@pytest.fixture(scope='module')
def full_bag(tmp_path_factory):
    # a live link command logs a line on the network node: /rosout has something to record
    step = '{type: reference, t_s: 0.0, attitude_deg: [10.0, 10.0, 10.0]}'
    cmd = '{type: command, t_s: 0.5, command: {kind: link, action: start, name: slow, spec: {delay_ticks: 1}}}'
    return _run(tmp_path_factory.mktemp('bags') / 'full', [f'events=[{step}, {cmd}]']).bag_dir


def test_metadata_names_the_ros_distro_of_the_wheels(full_bag):
    meta = yaml.safe_load((full_bag / 'metadata.yaml').read_text())
    assert meta['rosbag2_bagfile_information']['ros_distro'] == ROS_DISTRO == 'kilted'


def test_rosout_is_recorded_beside_the_data_and_kept_apart_from_it(full_bag):
    run = read_bag(full_bag)
    assert ROSOUT not in run.counts and ROSOUT not in run.series
    lines = [line for line in run.logs if line.node == 'network' and 'link start slow' in line.text]
    assert len(lines) == 1 and lines[0].level == 'INFO'
    assert lines[0].log_s == pytest.approx(0.5, abs=0.11)   # logged in the tick that applied it


def test_topic_selection_keeps_only_what_it_names(tmp_path, full_bag):
    res = _run(tmp_path / 'two', selection=TopicSelection(('/clock', '/plant/state_truth')))
    run = read_bag(res.bag_dir)
    assert set(run.counts) == {'/clock', '/plant/state_truth'} and run.logs == []
    full = read_bag(full_bag)
    assert run.counts['/clock'] == full.counts['/clock'] == 11
    # the lockstep still ran every tick: the same samples as the full bag's (before the link change)
    assert run.get('/plant/state_truth').values[:6].tolist() == full.get('/plant/state_truth').values[:6].tolist()


def test_exclude_regex_leaves_out_its_matches(tmp_path, full_bag):
    res = _run(tmp_path / 'ex', selection=TopicSelection(exclude=r'^/(secure_estimator|network)/|^/rosout$'))
    run = read_bag(res.bag_dir)
    full = read_bag(full_bag)
    assert set(run.counts) == {t for t in full.counts
                               if not t.startswith(('/secure_estimator/', '/network/'))}
    assert run.logs == [] and '/plant/measurement' in run.series


def test_a_bad_selection_is_refused_before_anything_starts(tmp_path, capfd):
    with pytest.raises(BagError, match=r'--topics: /no/such not recorded in this run; recordable: /clock'):
        run_scenario(load_scenario('step_response'), tmp_path / 'x', selection=TopicSelection(('/no/such',)))
    with pytest.raises(BagError, match='keep no topic'):
        run_scenario(load_scenario('step_response'), tmp_path / 'x', selection=TopicSelection(exclude='.'))
    with pytest.raises(BagError, match=r"--exclude '\[': not a regular expression"):
        TopicSelection(exclude='[')
    assert not (tmp_path / 'x').exists()
    assert cli.main(['run', 'step_response', '--topics', '/sim/ack', '--bag', str(tmp_path / 'y')]) == 2
    assert capfd.readouterr().err.strip().splitlines()[-1].startswith('error: --topics: /sim/ack not recorded')


def test_default_bag_names_are_unique_and_sort_in_time_order(tmp_path):
    now = time.time()
    first = default_bag_dir('uio_pitch_gyro_bias', tmp_path, now=now)
    first.mkdir()
    again = default_bag_dir('uio_pitch_gyro_bias', tmp_path, now=now)   # the same microsecond
    assert again != first and again.name == first.name + '-2'
    again.mkdir()
    later = default_bag_dir('uio_pitch_gyro_bias', tmp_path, now=now + 1e-6)
    later.mkdir()
    old_style = tmp_path / f'uio_pitch_gyro_bias-{time.strftime("%Y%m%d-%H%M%S", time.localtime(now - 60))}'
    old_style.mkdir()
    (tmp_path / 'uio_pitch_gyro_bias_other-20990101-000000').mkdir()   # another scenario
    assert bags_of('uio_pitch_gyro_bias', tmp_path) == [old_style, first, again, later]
    assert resolve_bag('uio_pitch_gyro_bias', tmp_path) == later
    assert resolve_bag(str(first), tmp_path) == first
    assert newest_bag([first, later, old_style]) == later
    with pytest.raises(BagError, match='not a rosbag2 directory, and no bag of a scenario of that name'):
        resolve_bag('step_response', tmp_path)


def test_analyze_takes_a_scenario_name_or_a_glob_and_reads_the_newest(tmp_path, full_bag, capfd,
                                                                      monkeypatch):
    monkeypatch.chdir(tmp_path)
    older = default_bag_dir('step_response')
    _run(older)
    newer = default_bag_dir('step_response')
    _run(newer, ['duration_s=2'])
    assert cli.main(['analyze', 'step_response', '--json']) == 0
    out = capfd.readouterr()
    assert f'analysing {newer}' in out.err
    assert '"duration_s": 2.0' in out.out
    assert cli.main(['analyze', str(older), str(newer)]) == 0       # what `bags/step_response-*` expands to
    assert f'analysing {newer} (the newest of 2)' in capfd.readouterr().err
    assert cli.main(['analyze', 'no_such_scenario']) == 2


def test_compare_of_non_encoding_runs_compares_what_is_common_and_says_what_not(tmp_path, full_bag, capfd):
    other = _run(tmp_path / 'other', selection=TopicSelection(('/clock', '/plant/state_truth'))).bag_dir
    figs = tmp_path / 'figs'
    assert cli.main(['compare', str(full_bag), str(other), '--plots', str(figs)]) == 0
    out = capfd.readouterr().out
    assert 'trajectory: 11 common samples' in out
    assert 'not compared: estimate: /controller/estimate has no samples in A and B' in out
    assert 'not compared: encoding_comparison.png: neither A nor B is a run of the encoding layer' in out
    assert sorted(os.listdir(figs)) == ['trajectory_comparison.png']
    assert f'figure: {figs / "trajectory_comparison.png"}' in out


def test_a_bag_still_being_recorded_is_never_recovered_under_its_recorder(tmp_path):
    """``analyze`` of a bag whose run is still recording (no metadata.yaml yet) refuses, instead of
    rebuilding it under the recorder; a scenario name skips it; once closed it reads as usual."""
    import rclpy

    from spacecraft_nodes.bag import being_recorded, needs_recovery
    from spacecraft_nodes.run.recorder import Recorder

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        bag = default_bag_dir('step_response', tmp_path)
        recorder = Recorder(bag, context=ctx)
        try:
            assert needs_recovery(bag) and being_recorded(bag)
            with pytest.raises(BagError, match='still being recorded by a running spacecraft run'):
                read_bag(bag)
            with pytest.raises(BagError, match='not a rosbag2 directory, and no bag of a scenario of that name'):
                resolve_bag('step_response', tmp_path)
            assert cli.main(['bag', 'recover', str(bag)]) == 2
            assert not (bag.parent / f'{bag.name}.recovering').exists()
        finally:
            recorder.close()
            recorder.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    assert not being_recorded(bag) and not needs_recovery(bag)
    assert resolve_bag('step_response', tmp_path) == bag
    assert read_bag(bag).counts['/clock'] == 0


def test_the_bag_is_read_in_the_order_rosbags_reads_it(tmp_path, full_bag):
    # bag_messages reads the MCAP with the mcap library and sorts by log time; rosbags' own reader
    # is the reference: the same messages, bytes and order (ties in the order they were written),
    # for a recorded bag and for one written out of time order across chunks
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore

    from spacecraft_nodes.bag import bag_messages
    from spacecraft_nodes.run.recorder import TYPESTORE

    typestore = get_typestore(TYPESTORE)
    shuffled = tmp_path / 'shuffled'
    writer = Writer(shuffled, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conns = [writer.add_connection(t, 'std_msgs/msg/String', typestore=typestore) for t in ('/a', '/b')]
    String = typestore.types['std_msgs/msg/String']
    for i, t_ns in enumerate([5, 3, 3, 9, 1, 3, 7, 1] * 40):   # ties and steps back
        writer.write(conns[i % 2], t_ns, typestore.serialize_cdr(String(data=str(i)), String.__msgtype__))
        if i % 50 == 49:   # several chunks (as the recorder ends them), overlapping in time
            writer.storage.close_chunk()
    writer.close()

    for bag in (full_bag, shuffled):
        with AnyReader([bag]) as reader:
            expected = [(c.topic, t_ns, bytes(raw)) for c, t_ns, raw in reader.messages()]
            topics = {c.topic for c in reader.connections}
        got = [(topic, t_ns, bytes(raw)) for topic, t_ns, raw in bag_messages(bag, topics)]
        assert len(got) > 50 and got == expected
    assert [m for m in got if m[0] == '/b'] == list(bag_messages(shuffled, ['/b']))


def test_a_bag_in_another_storage_is_refused_in_one_line(tmp_path, full_bag, capfd):
    import shutil

    bag = tmp_path / 'sqlite'
    shutil.copytree(full_bag, bag)
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())
    meta['rosbag2_bagfile_information']['storage_identifier'] = 'sqlite3'
    (bag / 'metadata.yaml').write_text(yaml.safe_dump(meta))
    with pytest.raises(BagError, match='a sqlite3 bag: only MCAP bags are read'):
        read_bag(bag)
    assert cli.main(['analyze', str(bag)]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'sqlite3' in err[0]
