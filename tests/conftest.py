"""Test-run isolation: every pytest run gets a ROS_DOMAIN_ID of its own and localhost discovery.

The id is chosen by locking ``/tmp/spacecraft_nodes_domain_<id>.lock`` (flock, held for the
whole session), so concurrent test runs on one machine never share a domain.  Set
``SPACECRAFT_TEST_DOMAIN_ID`` to force one.
"""
from __future__ import annotations

import fcntl
import os
import random

import pytest

_LOCK = None


def _claim_domain() -> int:
    global _LOCK
    forced = os.environ.get('SPACECRAFT_TEST_DOMAIN_ID')
    if forced:
        return int(forced)
    ids = list(range(1, 101))
    random.Random(os.getpid()).shuffle(ids)
    for i in ids:
        fh = open(f'/tmp/spacecraft_nodes_domain_{i}.lock', 'w')
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        _LOCK = fh
        return i
    raise RuntimeError('no free ROS_DOMAIN_ID in 1..100 for this test run')


def pytest_configure(config):
    os.environ['ROS_DOMAIN_ID'] = str(_claim_domain())
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'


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
