"""Encoder/decoder: exact cancellation, attack scaling, the guard (clip + report), bad eps."""
import numpy as np
import pytest

from spacecraft_nodes.encoding.core.encoding import (
    GUARD, XI_BOUND, Decoder, Encoder, EncodingError, EncodingGuardError, EncodingParameters,
    decode, encode, guard_xi)

U = np.array([0.3, -1.2, 0.05])


def test_defaults():
    p = EncodingParameters()
    assert p.eps == 0.15 and p.guard == 0.5 and p.xi_bound == 2.3
    assert p.eps_guard_free == pytest.approx(0.5 / 2.3)
    assert p.eps * p.xi_bound <= p.guard          # 0.15 sits within the guard


@pytest.mark.parametrize('xi', [-2.26, -1.0, 0.0, 0.7, 2.26])
def test_synchronised_encode_decode_cancels_to_rounding(xi):
    u_tx, a1 = encode(U, xi, 0.15)
    assert np.allclose(u_tx, (1 + 0.15 * xi) * U, rtol=1e-15)
    u_rx, a2 = decode(u_tx, xi, 0.15)
    assert np.allclose(u_rx, U, rtol=4e-16, atol=0)
    assert not a1 and not a2


def test_injected_torque_arrives_scaled_by_the_chaotic_factor():
    xi, u_a = 1.7, np.array([0.0, 1.0, 0.0])
    u_tx, _ = encode(U, xi, 0.15)
    u_rx, _ = decode(u_tx + u_a, xi, 0.15)
    assert np.allclose(u_rx, U + u_a / (1 + 0.15 * xi), rtol=1e-14)
    # the residual drive u_a eps xi / (1 + eps xi) is non-zero iff u_a != 0
    mismatch = u_rx - (U + u_a)
    assert np.allclose(mismatch, -u_a * 0.15 * xi / (1 + 0.15 * xi), atol=1e-15)


def test_eps_zero_is_an_exact_identity():
    xi = np.array([2.1, -0.3])
    u = np.tile(U, (2, 1))
    assert np.array_equal(encode(u, xi, 0.0)[0], u)
    assert np.array_equal(decode(u, xi, 0.0)[0], u)


def test_guard_clips_and_reports():
    xi = np.array([-5.0, -1.0, 0.0, 3.0, 3.4])
    used, active = guard_xi(xi, 0.15, GUARD)
    limit = GUARD / 0.15
    assert np.array_equal(active, [True, False, False, False, True])
    assert np.allclose(used, np.clip(xi, -limit, limit))
    assert np.all(0.15 * np.abs(used) <= GUARD + 1e-15)
    u_tx, active = encode(np.tile(U, (5, 1)), xi, 0.15)
    factors = u_tx[:, 0] / U[0]
    assert np.all((factors >= 1 - GUARD - 1e-15) & (factors <= 1 + GUARD + 1e-15))
    assert active.sum() == 2


def test_encoder_decoder_schedule_and_counters():
    enc = Encoder(EncodingParameters(), start_time_s=1.0)
    dec = Decoder(EncodingParameters(), start_time_s=1.0)
    # before the start: identity, no guard activity even far off the attractor
    assert np.array_equal(enc.encode(0.5, U, 10.0), U)
    assert np.array_equal(dec.decode(0.5, U, 10.0), U)
    assert enc.guard_count == 0 and dec.guard_count == 0
    # after the start: active, clipping an off-attractor xi_hat (e.g. an unsynchronised slave)
    u_tx = enc.encode(1.0, U, 10.0)
    assert np.allclose(u_tx, 1.5 * U) and enc.guard_count == 1 and enc.last_guard_active
    enc.encode(1.001, U, 1.0)
    assert enc.guard_count == 1 and not enc.last_guard_active
    # identical clipping on both sides keeps the cancellation exact while the guard is active
    assert np.allclose(dec.decode(1.0, u_tx, 10.0), U, rtol=1e-15)
    assert dec.guard_count == 1


def test_encoder_disabled_is_identity():
    enc = Encoder(EncodingParameters(), start_time_s=0.0, enabled=False)
    assert np.array_equal(enc.encode(5.0, U, 1.3), U)


def test_batched_encoder():
    params = [EncodingParameters(eps=e) for e in (0.0, 0.1, 0.2)]
    enc = Encoder(params, start_time_s=0.0, enabled=[True, True, False])
    u = enc.encode(0.0, np.tile(U, (3, 1)), np.array([1.0, 1.0, 1.0]))
    assert np.allclose(u, [U, 1.1 * U, U])


def test_eps_beyond_the_guard_on_the_attractor_raises_unless_allowed():
    with pytest.raises(EncodingGuardError, match='violates the guard'):
        EncodingParameters(eps=0.3)
    p = EncodingParameters(eps=0.3, allow_clipping_on_attractor=True)
    assert p.xi_limit == pytest.approx(GUARD / 0.3)


def test_eps_that_can_never_satisfy_the_guard_raises():
    with pytest.raises(EncodingGuardError, match='can never satisfy'):
        EncodingParameters(eps=1.0 / XI_BOUND, allow_clipping_on_attractor=True)
    with pytest.raises(EncodingGuardError, match='can never satisfy'):
        EncodingParameters(eps=2.0, allow_clipping_on_attractor=True)


@pytest.mark.parametrize('kwargs, message', [
    (dict(eps=-0.1), 'eps must be finite and >= 0'), (dict(eps=np.nan), 'eps must be finite and >= 0'),
    (dict(guard=1.0), r'guard must lie in \(0, 1\)'), (dict(guard=0.0), r'guard must lie in \(0, 1\)'),
    (dict(xi_bound=0.0), 'xi_bound must be finite and > 0')])
def test_bad_encoding_parameters_raise(kwargs, message):
    with pytest.raises(EncodingError, match=message):
        EncodingParameters(**kwargs)


def test_bad_start_time_raises():
    with pytest.raises(EncodingError, match='start time must be finite and >= 0'):
        Encoder(EncodingParameters(), start_time_s=-1.0)


def test_the_guard_free_boundary_and_a_small_attractor_bound_are_accepted():
    # eps = guard / xi_bound exactly keeps eps |xi| <= guard on the whole attractor: allowed
    edge = EncodingParameters(eps=GUARD / XI_BOUND)
    assert edge.eps == edge.eps_guard_free and edge.xi_limit == pytest.approx(XI_BOUND)
    # any positive bound below 1 is a valid attractor bound (its guard-free eps is guard / 0.8)
    small = EncodingParameters(eps=0.15, xi_bound=0.8)
    assert small.eps_guard_free == pytest.approx(0.625)


@pytest.mark.parametrize('params', [[], [EncodingParameters(), 0.15]])
def test_a_coder_needs_encoding_parameters(params):
    with pytest.raises(EncodingError,
                       match='^expected EncodingParameters or a non-empty sequence of them$'):
        Encoder(params)


def test_guard_counts_are_integers():
    enc = Encoder([EncodingParameters(), EncodingParameters()], start_time_s=0.0)
    for t in (0.0, 0.001, 0.002):
        enc.encode(t, np.tile(U, (2, 1)), np.array([10.0, 0.0]))
    assert enc.guard_count.tolist() == [3, 0] and enc.guard_count.dtype.kind == 'i'


def test_one_coder_computes_what_a_batch_of_one_computes():
    """A single encoder/decoder (the graph's; Python floats) against the same coder as a batch of
    one (arrays): the same outputs to rounding, the same guard flags and counts, before and after
    the start, clipping or not, eps = 0 an identity, non-finite xi propagated."""
    rng = np.random.default_rng(12)
    for eps in (0.0, 0.15, 0.3):
        p = EncodingParameters(eps=eps, allow_clipping_on_attractor=True)
        for cls, call in ((Encoder, 'encode'), (Decoder, 'decode')):
            one, batch = cls(p, start_time_s=0.5), cls([p], start_time_s=0.5)
            for t in np.arange(0.0, 1.0, 0.05):
                u, xi = rng.normal(size=3), rng.normal(scale=5.0)
                got = getattr(one, call)(t, u, xi)
                want = getattr(batch, call)(t, u[None, :], np.array([xi]))[0]
                np.testing.assert_allclose(got, want, rtol=1e-15, atol=0.0)
                assert bool(one.last_guard_active) == bool(batch.last_guard_active[0])
                assert int(one.guard_count) == int(batch.guard_count[0])
            nan_in = (getattr(one, call)(1.0, U, float('nan')),
                      getattr(batch, call)(1.0, U[None, :], np.array([float('nan')]))[0])
            assert np.isnan(nan_in[0]).all() and np.isnan(nan_in[1]).all()
    assert np.array_equal(Encoder(EncodingParameters(eps=0.0), 0.0).encode(1.0, U, 3.0), U)
