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


def _drive_with_state(link, n):
    """Drive ``n`` messages; return (lost, bad) with the chain's state at each offer."""
    lost, bad = np.empty(n, bool), np.empty(n, bool)
    for k in range(n):
        lost[k] = not link.offer(k, k)
        bad[k] = link.bad_state
        link.release(k)
    return lost, bad


def _run_lengths(flags):
    """Lengths of the runs of True in a boolean sequence."""
    edges = np.diff(np.concatenate([[0], flags.astype(int), [0]]))
    return np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)


def test_gilbert_elliott_loses_in_the_good_state_too():
    """``loss_good = drop_probability`` applies while the chain is on.

    With p_gb = 0.02, p_bg = 0.25 the chain is Bad a fraction p_gb / (p_gb + p_bg) = 0.0741 of
    the time; loss 0.1 in Good and 0.5 in Bad give a stationary loss rate
    (0.25 * 0.1 + 0.02 * 0.5) / 0.27 = 0.1296 (0.0370 if Good never lost).
    """
    p = LinkParameters(drop_probability=0.1, p_good_to_bad=0.02, p_bad_to_good=0.25, loss_bad=0.5)
    assert p.mean_loss_rate() == pytest.approx(0.035 / 0.27, rel=1e-12)
    lost, bad = _drive_with_state(LinkDirection(params=p, rng=stream(4, 'ge')), 200000)
    assert bad.mean() == pytest.approx(0.02 / 0.27, rel=0.05)
    assert lost[~bad].mean() == pytest.approx(0.1, rel=0.03)
    assert lost[bad].mean() == pytest.approx(0.5, rel=0.05)
    assert lost.mean() == pytest.approx(0.035 / 0.27, rel=0.03)


def test_gilbert_elliott_sojourn_times_are_geometric_with_the_given_rates():
    """The chain leaves Good with probability p_gb per message and Bad with p_bg.

    Mean sojourn in Good 1 / p_gb = 50 messages, in Bad 1 / p_bg = 4; with loss_bad = 0 and
    drop_probability = 0 nothing is lost although the chain visits Bad.
    """
    p = LinkParameters(p_good_to_bad=0.02, p_bad_to_good=0.25, loss_bad=0.0)
    lost, bad = _drive_with_state(LinkDirection(params=p, rng=stream(5, 'ge')), 200000)
    assert not lost.any()
    assert _run_lengths(bad).mean() == pytest.approx(4.0, rel=0.05)
    assert _run_lengths(~bad[np.argmax(bad):]).mean() == pytest.approx(50.0, rel=0.05)


def test_the_chain_off_never_enters_bad_and_needs_a_way_out_of_bad():
    link = LinkDirection(params=LinkParameters(p_good_to_bad=0.0, p_bad_to_good=0.0, loss_bad=1.0),
                         rng=stream(6, 'ge'))
    lost, bad = _drive_with_state(link, 2000)
    assert not bad.any() and not lost.any()
    with pytest.raises(ValueError, match=r'p_bad_to_good must be > 0 when p_good_to_bad > 0 '
                                         r'\(the Bad state would never end\)'):
        LinkParameters(p_good_to_bad=0.1, p_bad_to_good=0.0)


def test_stationary_loss_rate_formula():
    """(p_bg loss_good + p_gb loss_bad) / (p_gb + p_bg); the chain off leaves loss_good."""
    p = LinkParameters(drop_probability=0.1, p_good_to_bad=1.0, p_bad_to_good=0.5, loss_bad=0.7)
    assert p.mean_loss_rate() == pytest.approx((0.5 * 0.1 + 1.0 * 0.7) / 1.5, rel=1e-12)
    assert LinkParameters(drop_probability=0.2, p_bad_to_good=0.0).mean_loss_rate() == 0.2


def test_a_duplicate_carries_the_same_message():
    link = LinkDirection(params=LinkParameters(duplicate_probability=1.0), rng=stream(7, 'dup'))
    for k in range(5):
        assert link.offer(k, {'sample': k})
        assert link.release(k) == [{'sample': k}, {'sample': k}]
    assert link.stats.duplicated == 5 and link.stats.delivered == 10


def test_the_loss_draws_come_from_the_given_generator():
    """I.i.d. loss with the chain off draws one uniform per message: lost iff u < p."""
    link = LinkDirection(0, 0.5, np.random.default_rng(1234))
    lost = _drive(link, 500)
    expected = np.random.default_rng(1234).random(500) < 0.5
    assert np.array_equal(lost, expected)
