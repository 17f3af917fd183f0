import numpy as np
import pytest

from spacecraft_nodes.core.link import LinkDirection, LinkParameters
from spacecraft_nodes.core.rng import stream


def _drive(link, n):
    lost = []
    for k in range(n):
        lost.append(not link.offer(k, k))
        link.release(k)
    return np.array(lost)


def test_gilbert_elliott_loss_rate_and_bursts():
    p = LinkParameters(p_good_to_bad=0.02, p_bad_to_good=0.25, loss_bad=1.0)
    lost = _drive(LinkDirection(params=p, rng=stream(1, 'ge')), 200000)
    assert lost.mean() == pytest.approx(p.mean_loss_rate(), rel=0.05)
    # bursts: mean run length of consecutive losses is 1 / p_bad_to_good = 4
    runs = np.diff(np.flatnonzero(np.diff(np.concatenate([[0], lost.astype(int), [0]]))))[::2]
    assert runs.mean() == pytest.approx(4.0, rel=0.1)
    # i.i.d. loss at the same rate has mean run length 1 / (1 - rate), much shorter
    iid = _drive(LinkDirection(0, p.mean_loss_rate(), stream(1, 'iid')), 200000)
    runs_iid = np.diff(np.flatnonzero(np.diff(np.concatenate([[0], iid.astype(int), [0]]))))[::2]
    assert runs_iid.mean() < 1.2


def test_jitter_reorders_and_bounds_latency():
    link = LinkDirection(params=LinkParameters(delay_ticks=2, jitter_ticks=3), rng=stream(2, 'j'))
    got = []
    for k in range(2000):
        link.offer(k, k)
        got += [(k, m) for m in link.release(k)]
    lat = np.array([k - m for k, m in got])
    assert lat.min() == 2 and lat.max() == 5
    assert link.stats.reordered > 0
    order = [m for _, m in got]
    assert order != sorted(order)


def test_duplication_and_reconfigure():
    link = LinkDirection(params=LinkParameters(duplicate_probability=0.5), rng=stream(3, 'd'))
    delivered = sum(len(link.release(k)) for k in range(10000) if link.offer(k, k) or True)
    assert delivered == 10000 + link.stats.duplicated
    assert link.stats.duplicated == pytest.approx(5000, rel=0.05)
    link.reconfigure(duplicate_probability=0.0, delay_ticks=4)
    assert link.params.delay_ticks == 4
    with pytest.raises(ValueError, match='unknown link parameter'):
        link.reconfigure(bandwidth=3)
    with pytest.raises(ValueError, match='jitter_ticks'):
        link.reconfigure(jitter_ticks=-1)


def test_same_stream_same_link_behaviour():
    p = LinkParameters(jitter_ticks=2, p_good_to_bad=0.1, p_bad_to_good=0.3, duplicate_probability=0.1)
    runs = []
    for _ in range(2):
        link = LinkDirection(params=p, rng=stream(9, 'x'))
        runs.append([tuple(link.release(k)) for k in range(500) if link.offer(k, k) or True])
    assert runs[0] == runs[1]
