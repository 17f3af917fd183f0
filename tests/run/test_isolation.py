"""A private graph per run: a network namespace of its own, or a domain id no other run holds."""
import socket
import subprocess
import sys
import textwrap

import pytest

from spacecraft_nodes.run import isolation
from spacecraft_nodes.run.isolation import IsolationError, claim_private_domain, private_graph

_CHILD = textwrap.dedent('''
    import os, socket, sys
    from spacecraft_nodes.run.isolation import enter_private_network, IsolationError
    before = os.readlink('/proc/self/ns/net')
    try:
        enter_private_network()
    except IsolationError as exc:
        print('unavailable', exc); sys.exit(0)
    after = os.readlink('/proc/self/ns/net')
    s = socket.socket(); s.bind(('127.0.0.1', 0)); s.listen(); port = s.getsockname()[1]
    socket.create_connection(('127.0.0.1', port)).close()       # own loopback is up
    try:
        socket.create_connection(('127.0.0.1', int(sys.argv[1])), timeout=5).close()
        reached = 'yes'
    except ConnectionRefusedError:
        reached = 'no'
    print('isolated', before != after, 'host-reachable', reached)
''')


def test_a_private_network_cannot_reach_the_host_loopback():
    host = socket.socket()
    host.bind(('127.0.0.1', 0))
    host.listen()
    port = host.getsockname()[1]
    socket.create_connection(('127.0.0.1', port)).close()   # reachable from here
    out = subprocess.run([sys.executable, '-c', _CHILD, str(port)], capture_output=True, text=True, check=True)
    host.close()
    if out.stdout.startswith('unavailable'):
        pytest.skip(f'no network namespaces here: {out.stdout.strip()}')
    assert out.stdout.split() == ['isolated', 'True', 'host-reachable', 'no'], out.stderr


def test_fallback_claims_distinct_free_domains(tmp_path):
    ids = range(150, 153)
    got = [claim_private_domain(ids, str(tmp_path)) for _ in range(3)]
    assert sorted(got) == [150, 151, 152]
    with pytest.raises(IsolationError, match='no free ROS domain id in 150..152'):
        claim_private_domain(ids, str(tmp_path))


def test_private_graph_falls_back_to_a_claimed_domain(monkeypatch, tmp_path):
    def refuse():
        raise IsolationError('unshare(CLONE_NEWNET) failed: Operation not permitted')
    monkeypatch.setattr(isolation, 'enter_private_network', refuse)
    monkeypatch.setattr(isolation, 'claim_private_domain', lambda: 177)
    env = {'ROS_DOMAIN_ID': '5'}
    iso = private_graph(environ=env)
    assert (iso.mode, iso.domain_id, env['ROS_DOMAIN_ID']) == ('domain', 177, '177')
    assert 'Operation not permitted' in iso.describe()
    exposed = private_graph(expose=True, environ={'ROS_DOMAIN_ID': '5'})
    assert (exposed.mode, exposed.domain_id) == ('exposed', 5)


def test_an_exposed_run_says_whether_it_is_in_the_host_network():
    """A formation's members run exposed inside the formation's own network namespace: their
    graph is not in the host network, and their first line must not say it is."""
    exposed = isolation.Isolation('exposed', 5)
    assert 'in the host network' in exposed.describe()
    child = ('import sys\n'
             'from spacecraft_nodes.run import isolation\n'
             'try:\n'
             '    isolation.enter_private_network()\n'
             'except isolation.IsolationError as exc:\n'
             '    print("unavailable", exc); sys.exit(0)\n'
             'print(isolation.Isolation("exposed", 5).describe())\n')
    out = subprocess.run([sys.executable, '-c', child], capture_output=True, text=True, check=True)
    if out.stdout.startswith('unavailable'):
        pytest.skip(f'no network namespaces here: {out.stdout.strip()}')
    assert 'host network' not in out.stdout and 'network namespace that other processes share' in out.stdout
