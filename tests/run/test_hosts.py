"""Ground and space on separate hosts (``spacecraft run --hosts split``): the placement of the roles,
the discovery settings, and live split runs: the same bag as on one host, a stranger in the ground
segment that reaches nothing, and no namespace or veth left behind."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from spacecraft_nodes import cli
from spacecraft_nodes.graph.contract import load_contract
from spacecraft_nodes.run import hosts
from spacecraft_nodes.run.hosts import (ADDRESSES, HostsError, SplitHosts, discovery_environment, placement,
                                        reachable_roles)
from spacecraft_nodes.run.orchestrator import scenario_enables, scenario_flags, scenario_roles
from spacecraft_nodes.scenario import load_scenario, shipped_scenarios
from tests.graph_process import GraphProcess
from tests.bag_messages import data_messages_by_topic



def _topics(scenario):
    contract = load_contract().resolved(scenario_flags(scenario))
    return contract.active_topics(scenario_enables(scenario))


# -- placement: what may run where ---------------------------------------------------------------

@pytest.mark.parametrize('name', shipped_scenarios())
@pytest.mark.parametrize('security', [False, True])
def test_every_shipped_scenario_splits_with_the_link_as_the_only_crossing(name, security):
    # the authenticated link seals one sample per frame: a framed scenario runs it unframed
    scenario = load_scenario(name, [f'link.security.enabled={str(security).lower()}']
                             + (['link.frame_samples=1'] if security else []))
    seg = placement(scenario_roles(scenario), _topics(scenario))
    assert seg['plant'] == 'space' and seg['controller'] == 'ground' and seg['network'] == 'link'
    assert seg['sim_driver'] == seg['recorder'] == 'link'
    hops = {(seg[p], seg[s]) for t in _topics(scenario) for p in t.publishers if p in seg
            for s in t.barrier_subscribers if s in seg}
    assert ('space', 'ground') not in hops and ('ground', 'space') not in hops
    assert {('space', 'link'), ('link', 'ground'), ('ground', 'link'), ('link', 'space')} <= hops


def test_placement_refuses_a_role_whose_inputs_are_on_the_other_side(monkeypatch):
    scenario = load_scenario('uio_pitch_gyro_bias', [])
    monkeypatch.setitem(hosts.SEGMENT_OF_ROLE, 'uio', 'ground')
    with pytest.raises(HostsError, match=r'/plant/measurement goes from plant \(space\) to uio \(ground\)'):
        placement(scenario_roles(scenario), _topics(scenario))


def test_placement_refuses_a_role_without_a_segment():
    with pytest.raises(HostsError, match='role.s. telescope have no segment'):
        placement(['plant', 'network', 'controller', 'telescope'], [])


def test_each_segment_reaches_itself_and_the_link_only():
    seg = {'plant': 'space', 'uio': 'space', 'network': 'link', 'sim_driver': 'link', 'recorder': 'link',
           'controller': 'ground', 'secure_estimator': 'ground'}
    assert reachable_roles('plant', seg) == ['network', 'plant', 'recorder', 'sim_driver', 'uio']
    assert reachable_roles('controller', seg) == ['controller', 'network', 'recorder', 'secure_estimator',
                                                  'sim_driver']
    assert reachable_roles('network', seg) == sorted(seg)


def test_discovery_is_set_per_segment_in_one_place():
    space, ground = ADDRESSES['space'], ADDRESSES['ground']
    base = {'ROS_DOMAIN_ID': '9', 'ROS_STATIC_PEERS': 'stale', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    multicast = discovery_environment('multicast', 'space', base)
    assert multicast['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET' and 'ROS_STATIC_PEERS' not in multicast
    assert multicast['FASTDDS_BUILTIN_TRANSPORTS'] == 'UDPv4'          # no shared memory across segments
    assert multicast['ROS_DOMAIN_ID'] == '9'
    static = {s: discovery_environment('static', s, base) for s in ('space', 'link', 'ground')}
    assert static['space']['ROS_STATIC_PEERS'] == '10.200.1.1' == space.link_side
    assert static['ground']['ROS_STATIC_PEERS'] == '10.200.2.1' == ground.link_side
    assert static['link']['ROS_STATIC_PEERS'] == '10.200.1.2;10.200.2.2'
    assert {e['ROS_AUTOMATIC_DISCOVERY_RANGE'] for e in static.values()} == {'LOCALHOST'}
    server = {s: discovery_environment('server', s, base) for s in ('space', 'link', 'ground')}
    assert [server[s]['ROS_DISCOVERY_SERVER'] for s in ('space', 'link', 'ground')] == \
        ['10.200.1.1:11811', '127.0.0.1:11811', '10.200.2.1:11811']
    with pytest.raises(HostsError, match='--discovery must be one of multicast, static, server'):
        discovery_environment('mdns', 'space', base)


def test_namespaces_are_never_built_in_the_host_network():
    split = SplitHosts.for_scenario(load_scenario('step_response', []))
    with pytest.raises(HostsError, match='private network namespace of its own'):
        split.open()
    split.close()                                                    # nothing to take down


# -- the command line ---------------------------------------------------------------------------

@pytest.mark.parametrize('args, message', [
    (['--hosts', 'split', '--in-process'], 'cannot be combined with --expose or --in-process'),
    (['--hosts', 'split', '--expose'], 'cannot be combined with --expose or --in-process'),
    (['--discovery', 'server'], '--discovery and --secrets configure the segments of --hosts only'),
    (['--hosts', 'split', '--discovery', 'static=10.0.0.1'], '--hosts split sets the addresses itself'),
    (['--hosts', 'space', '--discovery', 'server', '--secrets', 'x'], 'name the discovery server, server=HOST'),
    (['--hosts', 'ground'], '--hosts ground needs --secrets DIR'),
    (['--packet-loss', '0.1'], '--packet-loss and --packet-delay-ms act on the veth pairs of --hosts split only'),
    (['--hosts', 'split', '--packet-loss', '1'], r'--packet-loss must be in [0, 1), got 1.0'),
    (['--hosts', 'space', '--secrets', '/nonexistent/run1'], 'no run.secret, run_nonce, link_keys.json there'),
])
def test_bad_host_options_exit_2(tmp_path, capsys, args, message):
    assert cli.main(['run', 'step_response', '--bag', str(tmp_path / 'b')] + args) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / 'b').exists()


def test_no_namespaces_fails_with_one_line_and_no_fallback(tmp_path, capsys, monkeypatch):
    from spacecraft_nodes.run import isolation

    def refuse():
        raise isolation.IsolationError('unshare(CLONE_NEWNET) failed: Operation not permitted')
    monkeypatch.setattr(isolation, 'enter_private_network', refuse)
    assert cli.main(['run', 'step_response', '--hosts', 'split', '--bag', str(tmp_path / 'b')]) == 1
    err = capsys.readouterr().err
    assert '--hosts split needs network namespaces: unshare(CLONE_NEWNET) failed' in err
    assert 'ROS_DOMAIN_ID' not in err.split('FAILED')[-1]                     # no domain fallback


# -- live split runs ----------------------------------------------------------------------------

_CAN_SPLIT = textwrap.dedent('''
    import ctypes, shutil, sys
    if shutil.which('ip') is None:
        print('the ip command (iproute2) is missing'); sys.exit(0)
    if ctypes.CDLL(None, use_errno=True).unshare(0x40000000) != 0:
        import os; print('unshare(CLONE_NEWNET):', os.strerror(ctypes.get_errno())); sys.exit(0)
    print('ok')
''')


@pytest.fixture(scope='module')
def namespaces():
    """Skip the live tests where this machine gives no network namespaces (no CAP_SYS_ADMIN)."""
    out = subprocess.run([sys.executable, '-c', _CAN_SPLIT], capture_output=True, text=True).stdout.strip()
    if out != 'ok':
        pytest.skip(f'--hosts split needs network namespaces, not available here: {out}')


_OUR_LINKS = {'link0', 'space0', 'ground0', 'space0b', 'space0p', 'ground0b', 'ground0p'}


def _host_view():
    """What a leak would leave in the host's network: named namespaces, and interfaces of the
    names a split run gives its veth ends (other runs on this machine may add their own)."""
    netns = subprocess.run(['ip', 'netns', 'list'], capture_output=True, text=True).stdout
    links = subprocess.run(['ip', '-o', 'link'], capture_output=True, text=True).stdout
    names = {ln.split(':')[1].strip().split('@')[0] for ln in links.splitlines() if ':' in ln}
    return netns, sorted(names & _OUR_LINKS)


def _segments(graph: GraphProcess) -> dict[str, str]:
    """The network namespace of each of the run's segments, from its node processes."""
    return {seg: os.readlink(f'/proc/{graph.child(module)}/ns/net')
            for seg, module in (('space', 'graph.plant_node'), ('link', 'graph.network_node'),
                                ('ground', 'graph.controller_node'))}


def _children(graph: GraphProcess) -> list[int]:
    out = subprocess.run(['pgrep', '-P', str(graph.pid)], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def _split(tmp_path, name, scenario, overrides, discovery):
    return GraphProcess('run', scenario, '--bag', str(tmp_path / name), '--hosts', 'split',
                        '--discovery', discovery, *sum((['--set', o] for o in overrides), []))


def _single(tmp_path, name, scenario, overrides):
    g = GraphProcess('run', scenario, '--bag', str(tmp_path / name), *sum((['--set', o] for o in overrides), []))
    assert g.finish(240) == 0, g.stderr
    return tmp_path / name



def _same_bag(a, b) -> str:
    """Assert that bags ``a`` and ``b`` are identical message for message (the check of
    /work/tools/compare_bags.py); return a one-line summary."""
    ma, mb = data_messages_by_topic(a), data_messages_by_topic(b)
    different = {t: (len(ma.get(t, [])), len(mb.get(t, []))) for t in set(ma) | set(mb) if ma.get(t) != mb.get(t)}
    assert not different, f'topics that differ (messages in a, b): {different}'
    return f'identical ({sum(map(len, ma.values()))} messages on {len(ma)} topics)'


@pytest.mark.parametrize('scenario, overrides, discovery', [
    ('uio_pitch_gyro_bias', ['duration_s=42'], 'multicast'),
    ('encoding_no_attack', ['duration_s=0.3'], 'static'),
    ('sse_rate_gyro_attack_defended', ['duration_s=41', 'link.security.enabled=true'], 'server'),
])
def test_a_split_run_records_the_bag_of_the_single_host_run(namespaces, tmp_path, scenario, overrides, discovery):
    before = _host_view()
    single = _single(tmp_path, 'single', scenario, overrides)
    split = _split(tmp_path, 'split', scenario, overrides, discovery)
    assert split.finish(240) == 0, split.stderr
    assert f'hosts split (discovery {discovery})' in split.stderr
    print(_same_bag(single, tmp_path / 'split'))
    assert _host_view() == before


_PROBE = textwrap.dedent('''
    """A stranger in one segment: counts what reaches it and (ground) forges plant torque commands."""
    import json, sys, time
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    FORGED_S = 1_000_000
    role, ticks = sys.argv[1], int(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node('probe_' + role)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    seen = {'clock': [], 'state_truth': 0, 'torque_genuine': 0, 'torque_forged': 0}
    node.create_subscription(Clock, '/clock', lambda m: seen['clock'].append(m.clock.sec + m.clock.nanosec * 1e-9), qos)
    node.create_subscription(JointState, '/plant/state_truth', lambda m: seen.__setitem__('state_truth', seen['state_truth'] + 1), qos)
    def on_torque(m):
        key = 'torque_forged' if m.header.stamp.sec == FORGED_S else 'torque_genuine'
        seen[key] += 1
    node.create_subscription(WrenchStamped, '/plant/torque_cmd', on_torque, qos)
    pub = node.create_publisher(WrenchStamped, '/plant/torque_cmd', qos) if role == 'ground' else None
    forged, start, matched = 0, None, 0
    deadline = time.monotonic() + 150
    print('probe: on the domain', flush=True)
    while time.monotonic() < deadline:
        n = len(seen['clock'])
        rclpy.spin_once(node, timeout_sec=0.05)
        if pub is not None:
            matched = max(matched, pub.get_subscription_count())
            for _ in range(len(seen['clock']) - n):
                w = WrenchStamped(); w.header.stamp.sec = FORGED_S; w.wrench.torque.y = 0.5
                pub.publish(w); forged += 1
        # count from the tick at which the stranger had found the plant's writer (its own writer
        # may match no reader at all: the recorder takes the network's commands from its ack channel)
        if start is None and node.count_publishers('/plant/state_truth'):
            start = len(seen['clock'])
        if start is not None and len(seen['clock']) - start >= ticks:
            break
    print(json.dumps({'clock_ticks': len(seen['clock']), 'counted_from': start, 'forged': forged,
                      'torque_subscribers_matched': matched,
                      'state_truth_writers_seen': node.count_publishers('/plant/state_truth'),
                      **{k: v for k, v in seen.items() if k != 'clock'}}), flush=True)
''')


def _probe(graph: GraphProcess, segment: str, module: str, discovery: str, ticks: int, udp_only: bool):
    """A probe in ``segment``'s namespace (that of the run's process running ``module``); with
    ``udp_only`` it uses the transports of the run's own participants, else also shared memory."""
    pid = graph.child(module)
    env = discovery_environment(discovery, segment, dict(os.environ))
    if not udp_only:
        env.pop('FASTDDS_BUILTIN_TRANSPORTS')
    return subprocess.Popen(['nsenter', f'--net=/proc/{pid}/ns/net', sys.executable, '-c', _PROBE, segment,
                             str(ticks)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


@pytest.mark.skipif(shutil.which('nsenter') is None, reason='nsenter (util-linux) is not installed')
def test_a_publisher_in_the_ground_segment_reaches_nothing_on_the_plant_command_topic(namespaces, tmp_path):
    """With the discovery server every participant learns of every other, so the stranger in the
    ground namespace knows the plant's endpoints: still nothing flows between it and the space
    segment, and the recorder (in the link namespace, reachable) records none of it: it takes
    the network's commands from the network's ack channel, not over DDS."""
    overrides = ['duration_s=60']
    split = GraphProcess('run', 'step_response', '--bag', str(tmp_path / 'split'), '--hosts', 'split',
                         '--discovery', 'server', '--realtime', '2', *sum((['--set', o] for o in overrides), []))
    split.wait_for('graph ready', 180)
    # the stranger may use every transport; the space probe stands for the space segment's nodes
    ground = _probe(split, 'ground', 'graph.controller_node', 'server', 60, udp_only=False)
    space = _probe(split, 'space', 'graph.plant_node', 'server', 60, udp_only=True)
    try:
        ground_out, ground_err = ground.communicate(timeout=200)
        space_out, space_err = space.communicate(timeout=200)
    finally:
        for p in (ground, space):
            if p.poll() is None:
                p.kill()
    assert split.finish(240) == 0, split.stderr
    g = json.loads(ground_out.strip().splitlines()[-1])
    s = json.loads(space_out.strip().splitlines()[-1])
    assert g['counted_from'] is not None and s['counted_from'] is not None, (g, s, ground_err[-2000:], space_err[-2000:])
    # the ground stranger is on the graph (the driver's /clock reaches it through the link namespace)
    # and was told of the plant's writer, yet receives nothing of the space segment; what it can
    # hear is what the network node itself sends (the commands as the link delivered them)
    assert g['clock_ticks'] - g['counted_from'] >= 60 and g['forged'] >= 60
    assert g['state_truth_writers_seen'] >= 1 and g['state_truth'] == 0
    # the space stranger hears the link's genuine commands, and not one of the ground's forgeries
    assert s['state_truth'] > 0 and s['torque_genuine'] > 0 and s['torque_forged'] == 0
    # nor did the recorder take any: the bag is the single-host run's
    print(_same_bag(_single(tmp_path, 'single', 'step_response', overrides), tmp_path / 'split'))


def test_ctrl_c_takes_the_segments_down(namespaces, tmp_path):
    """The namespaces are held by the run's descriptors and its children only: once the run has
    exited and none of its children is left, nothing holds them."""
    before = _host_view()
    split = GraphProcess('run', 'step_response', '--bag', str(tmp_path / 'split'), '--hosts', 'split',
                         '--realtime', '1', '--set', 'duration_s=600')
    split.wait_for('graph ready', 180)
    seen, children = _segments(split), _children(split)
    assert len(set(seen.values())) == 3 and os.readlink('/proc/self/ns/net') not in seen.values()
    split.proc.send_signal(signal.SIGINT)
    assert split.finish(120) == 130, split.stderr
    assert 'bag closed at tick' in split.stderr
    assert _gone(children, 0.0), 'a child of the run outlived it'
    assert _host_view() == before


def test_the_three_commands_of_real_hosts_record_the_single_host_bag(tmp_path):
    """The README's commands for two machines, here on one (the segments then share its network;
    the point is the wiring: shared secrets, static peers, the link waiting for the segments)."""
    overrides = ['--set', 'duration_s=10', '--set', 'link.security.enabled=true']
    common = ['--secrets', str(tmp_path / 'run1'), '--discovery', 'static=127.0.0.1']
    link = GraphProcess('run', 'step_response', *overrides, '--hosts', 'link', *common, '--bag', str(tmp_path / 'link'))
    link.wait_for('copy the directory to the other hosts')
    assert sorted(p.name for p in (tmp_path / 'run1').iterdir()) == ['link_keys.json', 'run.secret', 'run_nonce']
    assert (tmp_path / 'run1').stat().st_mode & 0o077 == 0
    segments = [GraphProcess('run', 'step_response', *overrides, '--hosts', seg, *common, '--bag', str(tmp_path / seg))
                for seg in ('ground', 'space')]
    assert link.finish(300) == 0, link.stderr
    assert 'hosts link (discovery static)' in link.stderr
    for seg in segments:
        assert seg.alive(), seg.stderr           # a segment runs until it is told to stop
        seg.interrupt()
        assert seg.finish(60) == 130, seg.stderr
    assert sorted(p.name for p in (tmp_path / 'space' / 'logs').iterdir()) == ['plant.log']
    assert sorted(p.name for p in (tmp_path / 'ground' / 'logs').iterdir()) == ['controller.log']
    single = _single(tmp_path, 'single', 'step_response', ['duration_s=10', 'link.security.enabled=true'])
    print(_same_bag(single, tmp_path / 'link'))


def _alive(pid: int) -> bool:
    try:
        return Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0] != 'Z'
    except OSError:
        return False


def _gone(pids, timeout_s=60.0) -> bool:
    """Until none of ``pids`` is alive (PR_SET_PDEATHSIG ends the nodes of a killed orchestrator)."""
    import time

    deadline = time.monotonic() + timeout_s
    while any(map(_alive, pids)):
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.05)
    return True


@pytest.mark.parametrize('failure', ['a node dies', 'the orchestrator is killed'])
def test_a_failed_split_run_leaves_no_namespace(namespaces, tmp_path, failure):
    before = _host_view()
    split = GraphProcess('run', 'step_response', '--bag', str(tmp_path / 'split'), '--hosts', 'split',
                         '--realtime', '1', '--set', 'duration_s=600')
    split.wait_for('graph ready', 180)
    seen, children = _segments(split), _children(split)
    assert len(set(seen.values())) == 3
    if failure == 'a node dies':
        os.kill(split.child('graph.plant_node'), signal.SIGKILL)
        assert split.finish(120) == 1, split.stderr
        assert "node 'plant' exited" in split.stderr
        assert _gone(children, 0.0), 'a child of the run outlived it'
    else:
        split.proc.kill()
        split.finish(60)
        assert _gone(children), 'the nodes outlived their orchestrator'
    assert _host_view() == before
