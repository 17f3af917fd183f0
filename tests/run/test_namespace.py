"""ROS namespaces: relative topic names, ``spacecraft run --namespace``, formations side by side."""
from __future__ import annotations

import subprocess
import sys
import threading

import pytest
import yaml

from spacecraft_nodes.analysis import analyze, analyze_run
from spacecraft_nodes.bag import BagError, bag_namespace, read_bag
from spacecraft_nodes.graph.contract import (ContractError, contract_name, load_contract, resolve_name,
                                             validate_namespace)
from spacecraft_nodes.run import formation
from spacecraft_nodes.run.orchestrator import run_scenario
from spacecraft_nodes.scenario import load_scenario, shipped_scenarios

CLI = [sys.executable, '-m', 'spacecraft_nodes.cli']
SOLO = ('sse_roll_angle_attack', ['duration_s=4.0', 'sensor_attacks.0.start_s=2.0'])
# ROS infrastructure keeps its global name; /diagnostics is lockstep and recorded, so it is the run's own
GLOBAL = {'/rosout', '/parameter_events'}


def _same(a, b, path='doc'):
    """Two analysis documents agree: the same keys, numbers within a relative 1e-9."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), f'{path}: keys {set(a) ^ set(b)}'
        for k in a:
            _same(a[k], b[k], f'{path}.{k}')
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f'{path}[{i}]')
    elif isinstance(a, float):
        assert b == pytest.approx(a, rel=1e-9, abs=1e-12), path
    else:
        assert a == b, path


def _comparable(doc):
    return {k: v for k, v in doc.items() if k not in ('bag', 'namespace', 'mode')}


def _topics(bag):
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        return {c.topic: c.msgcount for c in reader.connections}


# -- names ---------------------------------------------------------------------------------------
def test_one_function_resolves_contract_names_for_a_namespace():
    contract = load_contract()
    assert validate_namespace('sc1') == validate_namespace('/sc1') == '/sc1'
    assert validate_namespace('/') == '/'
    assert validate_namespace('/fleet/sc_2') == '/fleet/sc_2'
    for name, spec in contract.topics.items():
        assert spec.absolute == (name in GLOBAL), name
        assert resolve_name(name) == name                       # the default namespace: unchanged
        fq = resolve_name(name, 'sc1')
        assert fq == (name if name in GLOBAL else '/sc1' + name)
        assert contract_name(fq, '/sc1') == name
        assert spec.ros_name == (name if name in GLOBAL else name[1:])
    assert resolve_name('/clock', '/sc1') == '/sc1/clock'
    assert contract_name('/sc2/plant/measurement', '/sc1') is None
    assert contract_name('/plant/measurement', '/sc1') is None


@pytest.mark.parametrize('bad', ['', '1sc', 'sc-1', '/sc1/', '//sc1', 'sc 1', '~/sc1', '/sc1/{x}'])
def test_a_bad_namespace_is_refused_in_one_line(bad):
    with pytest.raises(ContractError, match='not a valid ROS namespace') as err:
        validate_namespace(bad)
    assert '\n' not in str(err.value)


def test_the_bag_namespace_is_found_from_its_topics():
    assert bag_namespace(['/rosout', '/plant/measurement', '/clock']) == '/'
    assert bag_namespace(['/rosout', '/sc1/plant/measurement', '/sc1/clock']) == '/sc1'
    assert bag_namespace(['/sc1/clock'], 'sc1') == '/sc1'
    with pytest.raises(BagError, match='several namespaces'):
        bag_namespace(['/sc1/clock', '/sc2/clock'])
    with pytest.raises(BagError, match='no topic of namespace /sc2'):
        bag_namespace(['/sc1/clock'], 'sc2')


@pytest.mark.parametrize('args', [
    ['run', 'step_response', '--namespace', '1bad'],
    ['run', 'step_response', '--namespace', 'sc1/'],
    ['inject', 'link', 'start', 'x', '--namespace', 'a-b'],
])
def test_a_bad_namespace_exits_2_with_one_line(args, tmp_path):
    out = subprocess.run(CLI + args + (['--bag', str(tmp_path / 'b')] if args[0] == 'run' else []),
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and 'not a valid ROS namespace' in out.stderr
    assert not (tmp_path / 'b').exists()


# -- a namespaced run -------------------------------------------------------------------------------
@pytest.fixture(scope='module')
def solo(tmp_path_factory):
    """The solo run, in the default namespace (the reference of the tests below)."""
    bag = tmp_path_factory.mktemp('solo') / 'bag'
    res = run_scenario(load_scenario(*SOLO), bag, in_process=True, log=lambda m: None)
    assert res.ok, res.error
    return bag


def test_a_namespaced_run_records_only_its_namespace_and_analyzes_as_the_plain_run(tmp_path, solo):
    res = run_scenario(load_scenario(*SOLO), tmp_path / 'ns', in_process=True, log=lambda m: None,
                       namespace='sc1')
    assert res.ok, res.error
    topics = _topics(tmp_path / 'ns')
    assert {t for t in topics if not t.startswith('/sc1/')} == {'/rosout'}
    plain = _topics(solo)
    assert {resolve_name(t, '/sc1'): n for t, n in plain.items() if t != '/rosout'} == \
        {t: n for t, n in topics.items() if t != '/rosout'}
    assert topics['/sc1/clock'] == 41
    doc = analyze(tmp_path / 'ns')
    assert doc['namespace'] == '/sc1' and 'namespace' not in analyze(solo)
    _same(_comparable(analyze(solo)), _comparable(doc))
    assert doc['secure_estimation']['attacked_sensors'] == [4]
    # analyze --namespace: the bag's own, or a refusal in one line
    assert read_bag(tmp_path / 'ns', namespace='/sc1').namespace == '/sc1'
    out = subprocess.run(CLI + ['analyze', str(tmp_path / 'ns'), '--namespace', 'sc2'],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and 'no topic of namespace /sc2' in out.stderr
    # replay reads the namespaced bag by its contract names: the estimator gets the same inputs
    from spacecraft_nodes.run.replay import replay_bag

    replays = {}
    for name, bag in (('ns', tmp_path / 'ns'), ('solo', solo)):
        res = replay_bag(bag, tmp_path / f'replay_{name}', log=lambda m: None)
        assert res.ok, res.error
        replays[name] = analyze(tmp_path / f'replay_{name}')
    assert replays['ns']['secure_estimation']['samples'] == 41
    _same(_comparable(replays['solo']), _comparable(replays['ns']))


def test_node_processes_take_the_namespace_and_their_parameters(tmp_path, solo):
    """Multi-process: each node gets -r __ns:=/sc1 and its parameters file keyed by its fully
    qualified name (with a bare key the nodes would run on their defaults: no attack, no estimator)."""
    res = run_scenario(load_scenario(*SOLO), tmp_path / 'mp', log=lambda m: None, namespace='sc1')
    assert res.ok, res.error
    topics = _topics(tmp_path / 'mp')
    assert {t for t in topics if not t.startswith('/sc1/')} == {'/rosout'}
    doc, ref = analyze(tmp_path / 'mp'), analyze(solo)
    assert doc['messages'] == ref['messages']
    assert doc['secure_estimation']['attacked_sensors'] == [4]
    for axis in ('roll', 'pitch', 'yaw'):
        assert doc['control'][axis]['final_attitude_deg'] == pytest.approx(
            ref['control'][axis]['final_attitude_deg'], abs=1e-6)


def test_graphs_in_two_namespaces_of_one_domain_run_side_by_side(tmp_path):
    """No roster (admit_only_run off): the other-graph check sees only the run's own clock, and
    each graph's lockstep counts only its own topics (both overlap for their whole run: realtime)."""
    scenario = load_scenario('step_response', ['duration_s=2.0'])
    results = {}

    def run(ns):
        results[ns] = run_scenario(scenario, tmp_path / ns, in_process=True, realtime=1.0,
                                   log=lambda m: None, namespace=ns)

    threads = [threading.Thread(target=run, args=(ns,)) for ns in ('sc1', 'sc2')]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    for ns in ('sc1', 'sc2'):
        assert results[ns].ok, results[ns].error
        counts = _topics(tmp_path / ns)
        assert counts[f'/{ns}/clock'] == scenario.n_ticks
        assert counts[f'/{ns}/plant/measurement'] == scenario.n_ticks
    _same(_comparable(analyze(tmp_path / 'sc1')), _comparable(analyze(tmp_path / 'sc2')))


# -- a formation ------------------------------------------------------------------------------------
def test_the_shipped_formation_is_valid():
    f = formation.load_formation('formation_link_attack')
    assert [m.name for m in f.members] == ['sc1', 'sc2']
    assert formation.formation_file('step_response') is None
    for m in f.members:
        load_scenario(m.scenario, list(m.overrides), m.seed)


def test_a_bad_formation_exits_2_with_one_line(tmp_path):
    bad = tmp_path / 'f.yaml'
    bad.write_text(yaml.safe_dump({'formation': {'members': {'sc1': {'scenario': 'step_response'},
                                                             '9x': {'scenario': 'step_response'}}}}))
    out = subprocess.run(CLI + ['run', str(bad), '--bag', str(tmp_path / 'b')],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert 'members.9x' in out.stderr and not (tmp_path / 'b').exists()


def test_a_formation_runs_its_members_side_by_side_each_as_its_solo_run(tmp_path, solo):
    name = SOLO[0]
    spec = {'formation': {'name': 'pair', 'seed': 4, 'members': {
        'sc1': {'scenario': name, 'set': {'duration_s': 4.0, 'sensor_attacks.0.start_s': 2.0}},
        'sc2': {'scenario': name, 'set': {'duration_s': 4.0, 'sensor_attacks': []}}}}}
    path = tmp_path / 'pair.yaml'
    path.write_text(yaml.safe_dump(spec))
    f = formation.load_formation(path)
    codes = formation.run_formation(f, tmp_path / 'bag', in_process=True, log=lambda m: None)
    assert codes == {'sc1': 0, 'sc2': 0}, [(tmp_path / 'bag' / f'{m}.out').read_text() for m in codes]
    for ns in ('sc1', 'sc2'):    # each member's bag has its own namespace only
        assert {t for t in _topics(tmp_path / 'bag' / ns) if not t.startswith(f'/{ns}/')} == {'/rosout'}
    doc = formation.analyze_formation(tmp_path / 'bag')
    assert doc['formation'] == 'pair' and list(doc['members']) == ['sc1', 'sc2']
    _same(_comparable(analyze(solo)), _comparable(doc['members']['sc1']))
    clean = load_scenario(name, ['duration_s=4.0', 'sensor_attacks=[]'])
    res = run_scenario(clean, tmp_path / 'clean', in_process=True, log=lambda m: None)
    assert res.ok, res.error
    _same(_comparable(analyze(tmp_path / 'clean')), _comparable(doc['members']['sc2']))
    # the attack's effect side by side: only sc1's estimate follows the roll bias
    assert doc['members']['sc1']['secure_estimation']['attacked_sensors'] == [4]
    assert doc['members']['sc2']['secure_estimation']['attacked_sensors'] == []
    out = subprocess.run(CLI + ['analyze', str(tmp_path / 'bag')], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and '--- sc1 ---' in out.stdout and '--- sc2 ---' in out.stdout


def test_spacecraft_scenarios_lists_the_formations_with_their_members(capsys):
    from spacecraft_nodes.cli import main as cli_main

    assert cli_main(['scenarios']) == 0
    lines = capsys.readouterr().out.splitlines()
    listed = [line for line in lines if line.split()[0] in formation.shipped_formations()]
    assert len(listed) == len(formation.shipped_formations()) >= 1
    for line in listed:
        f = formation.load_formation(line.split()[0])
        assert 'formation (' in line and all(f'{m.name}: {m.scenario}' in line for m in f.members)
    assert len(lines) == len(listed) + len(shipped_scenarios())
