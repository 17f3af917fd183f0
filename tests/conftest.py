"""Test-run isolation: every pytest run, and every test module in it, gets a ROS_DOMAIN_ID of its
own, with localhost discovery.

An id is chosen by locking ``/tmp/spacecraft_nodes_domain_<id>.lock`` (flock), so concurrent test
runs on one machine never share a domain.  The session holds one id for its whole life; each test
module then claims another for its own tests and releases it at the module's end, so a graph that a
failed test of one module left behind can never reach the exposed graphs of another.  Every graph a
test starts with :class:`tests.graph_process.GraphProcess` is ended when its test (or, for a
module-scoped fixture, its module) ends, whatever the outcome.  Set ``SPACECRAFT_TEST_DOMAIN_ID`` to
force one id for everything.

The test process itself never enters a network namespace: a test that calls ``cli.main(['run',
...])`` in-process would otherwise move pytest into a namespace of its own (``private_graph``),
after which Fast DDS in this process, which keeps the network it first saw, can no longer discover
any node process it starts.  In the test process the module's own domain is the private graph.
"""
from __future__ import annotations

import fcntl
import os
import random

import pytest

from tests.graph_process import end_all, started

TEST_DOMAIN_IDS = range(1, 101)   # below the orchestrator's own fallback ids (run.isolation)
_SESSION_LOCK = None
_rng = random.Random(os.getpid())


def _claim_domain():
    """Lock a free domain id of :data:`TEST_DOMAIN_IDS`; return ``(id, open lock file)``."""
    ids = list(TEST_DOMAIN_IDS)
    _rng.shuffle(ids)
    for i in ids:
        fh = open(f'/tmp/spacecraft_nodes_domain_{i}.lock', 'w')
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        return i, fh
    raise RuntimeError(f'no free ROS_DOMAIN_ID in {TEST_DOMAIN_IDS.start}..{TEST_DOMAIN_IDS.stop - 1} '
                       'for this test run')


def pytest_configure(config):
    global _SESSION_LOCK
    forced = os.environ.get('SPACECRAFT_TEST_DOMAIN_ID')
    if forced:
        os.environ['ROS_DOMAIN_ID'] = forced
    else:
        domain, _SESSION_LOCK = _claim_domain()
        os.environ['ROS_DOMAIN_ID'] = str(domain)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    from spacecraft_nodes.run import isolation

    isolation.enter_private_network = _stay_in_the_host_network


def _stay_in_the_host_network() -> None:
    """``enter_private_network`` for the test process (module docstring): a no-op."""


@pytest.fixture(scope='module', autouse=True)
def module_domain():
    """A ROS domain of the test module's own (see the module docstring)."""
    if os.environ.get('SPACECRAFT_TEST_DOMAIN_ID'):
        yield int(os.environ['ROS_DOMAIN_ID'])
        return
    session = os.environ['ROS_DOMAIN_ID']
    domain, lock = _claim_domain()
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    try:
        yield domain
    finally:
        end_all()
        os.environ['ROS_DOMAIN_ID'] = session
        lock.close()


@pytest.fixture
def test_domain(module_domain):
    """A ROS domain of this one test's own, for a test that reads the ROS graph (endpoints, node
    names), where the participants of the module's earlier tests may not have left yet."""
    if os.environ.get('SPACECRAFT_TEST_DOMAIN_ID'):
        yield module_domain
        return
    domain, lock = _claim_domain()
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    try:
        yield domain
    finally:
        os.environ['ROS_DOMAIN_ID'] = str(module_domain)
        lock.close()


@pytest.fixture(autouse=True)
def _graphs_end_with_their_test():
    before = started()
    yield
    end_all(keep=before)     # those of a module-scoped fixture end with the module


#: The longest test files, handed to the workers first (``scripts/test.sh`` runs two, a file each at
#: a time): a long file that comes up last keeps one worker busy while the other has nothing left.
#: A scheduling hint only (from ``--durations``); any order is correct.
LONGEST_FILES = ('tests/run/test_hosts.py', 'tests/encoding/test_graph.py', 'tests/fault_diagnosis/test_graph.py',
                 'tests/live/test_browser_demos.py', 'tests/report/test_report_cli.py',
                 'tests/secure_estimation/test_graph.py', 'tests/run/test_security_rings.py',
                 'tests/run/test_attack_matrix.py', 'tests/run/test_durability.py', 'tests/ros/test_diagnostics.py')


@pytest.hookimpl(trylast=True)   # after pytest-randomly's shuffle, which it keeps within each group
def pytest_collection_modifyitems(session, config, items):
    rank = {name: i for i, name in enumerate(LONGEST_FILES)}
    items.sort(key=lambda item: rank.get(item.nodeid.split('::', 1)[0], len(rank)))


def pytest_report_header(config):
    return f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID')} (claimed for this run)"


@pytest.fixture
def bag_dir(tmp_path):
    return tmp_path / 'bag'


@pytest.fixture
def saved_figures(monkeypatch):
    """Every matplotlib Figure written during the test, by the path it was written to.

    Wraps ``Figure.savefig`` (the file is still written), so a test can check what a plotting
    function drew — the data behind each line, the labels and titles — and not just that a
    file appeared.  A closed figure keeps its artists, so this works after ``plt.close``.
    """
    from pathlib import Path

    from matplotlib.figure import Figure

    saved = {}
    original = Figure.savefig

    def savefig(self, fname, *args, **kwargs):
        saved[Path(fname).resolve()] = self
        return original(self, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, 'savefig', savefig)
    return saved
