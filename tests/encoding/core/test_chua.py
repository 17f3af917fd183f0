"""Chua master/slave: attractor, coupling threshold (derived, checked numerically), sync."""
import numpy as np
import pytest

from spacecraft_nodes.encoding.core.chua import (
    MASTER_INITIAL_STATE, ChuaError, ChuaMaster, ChuaParameters, ChuaSlave, attractor_state,
    check_step_resolution, chua_diode, chua_diode_slope, chua_rhs, conditional_lyapunov_exponent,
    coupling_threshold, integrate_to_attractor, pecora_carroll_poles, simulate_sync, slave_rhs,
    x_error_contraction_rate)
from spacecraft_nodes.encoding.core.encoding import XI_BOUND
from spacecraft_nodes.encoding.core.metrics import sync_error_at, sync_error_at_0_3s
from spacecraft_nodes.core.integrators import rk4_advance, rk4_step

P = ChuaParameters()


@pytest.fixture(scope='module')
def sync_batch():
    """One master, slaves at lc = 1.05 lc*, 8 (default), -2 and -4, over 2 s."""
    lc_star = coupling_threshold(P)
    lcs = np.array([1.05 * lc_star, 8.0, -2.0, -4.0])
    return lcs, simulate_sync(2.0, P, lc=lcs)


def test_diode_is_piecewise_linear_with_the_two_slopes():
    v = np.array([-3.0, -0.5, 0.0, 0.5, 3.0])
    assert np.allclose(chua_diode(v), np.where(np.abs(v) < 1, P.m0 * v,
                                               P.m1 * v + np.sign(v) * (P.m0 - P.m1)))
    assert np.array_equal(chua_diode_slope(v), np.where(np.abs(v) < 1, P.m0, P.m1))


def test_rhs_matches_the_textbook_equations_and_time_scale():
    from spacecraft_nodes.encoding.core.chua import _rhs_constants
    _rhs_constants.cache_clear()        # build the constants now, not from an earlier cache
    s = np.array([[1.3, -0.2, 0.7], [-0.4, 0.1, -2.0]])
    x, y, z = s.T
    want = P.time_scale * np.stack([P.alpha * (y - x - chua_diode(x)), x - y + z,
                                    -P.beta * y], axis=-1)
    assert np.allclose(chua_rhs(0.0, s, P), want, rtol=1e-14, atol=1e-12)


def test_slave_with_zero_innovation_reproduces_the_master_bit_for_bit():
    s = attractor_state(P)
    slave = ChuaSlave(P, 8.0, s)
    master = ChuaMaster(P, s)
    slave.receive(master.xi)            # e_n = 0 exactly
    for k in range(50):
        slave.advance(k * 1e-3, 1e-3, 4)
        master.advance(k * 1e-3, 1e-3, 4)
        slave.receive(master.xi)
    assert np.array_equal(slave.state, master.state)


def test_one_circuit_integrates_as_the_array_right_hand_side_does():
    """A single master or slave (three Python floats) against rk4_advance of chua_rhs / slave_rhs
    on the array: the same map, so one period from anywhere on the attractor agrees to rounding,
    and over 2 s of chaos the two stay on the attractor together (no bit equality asserted)."""
    rng = np.random.default_rng(11)
    states = attractor_state(P) + rng.normal(scale=0.5, size=(200, 3))
    for s in states:
        master = ChuaMaster(P, s)
        master.advance(0.0, 1e-3, 4)
        np.testing.assert_allclose(master.state, rk4_advance(chua_rhs, 0.0, s, 1e-3, 4, P),
                                   rtol=1e-13, atol=1e-13)
        slave = ChuaSlave(P, 8.0, s)
        e = slave.receive(s[0] + rng.normal())
        slave.advance(0.0, 1e-3, 4)
        np.testing.assert_allclose(
            slave.state, rk4_advance(slave_rhs, 0.0, s, 1e-3, 4, e, slave.coupling_vector, P),
            rtol=1e-13, atol=1e-13)
    single, batch = ChuaMaster(P), ChuaMaster(P, np.tile(attractor_state(P), (2, 1)))
    for k in range(2000):
        single.advance(k * 1e-3, 1e-3, 4)
        batch.advance(k * 1e-3, 1e-3, 4)
        if k < 100:   # before chaos has amplified the last bits
            np.testing.assert_allclose(batch.state[0], single.state, rtol=1e-9, atol=1e-9)
    assert abs(single.xi) < XI_BOUND and np.all(np.abs(batch.xi) < XI_BOUND)


def test_a_batch_of_circuits_steps_each_member_as_one_circuit_does():
    """The array right-hand side rounds each product and sum on its own, as the one-circuit path
    on floats does (no BLAS product, which an FMA kernel such as OpenBLAS's SkylakeX fuses), so a
    batch member and a single circuit are the same arithmetic on every CPU: the core loop's batch
    and the graph's single circuits then agree bit for bit (tests/encoding/test_graph.py)."""
    rng = np.random.default_rng(5)
    states = attractor_state(P) + rng.normal(scale=0.5, size=(14, 3))
    masters = ChuaMaster(P, states)
    received = states[:, 0] + rng.normal(scale=1e-3, size=14)
    slaves = ChuaSlave(P, np.full(14, 8.0), states)
    slaves.receive(received)
    masters.advance(0.0, 1e-3, 4)
    slaves.advance(0.0, 1e-3, 4)
    for i, s in enumerate(states):
        master = ChuaMaster(P, s)
        master.advance(0.0, 1e-3, 4)
        slave = ChuaSlave(P, 8.0, s)
        slave.receive(received[i])
        slave.advance(0.0, 1e-3, 4)
        np.testing.assert_array_equal(masters.state[i], master.state)
        np.testing.assert_array_equal(slaves.state[i], slave.state)


def test_attractor_is_the_double_scroll_within_the_xi_bound():
    m = ChuaMaster(P)
    xs = []
    for k in range(4000):                 # 4 s at time scale 50 = 200 circuit units
        m.advance(k * 1e-3, 1e-3, 4)
        xs.append(float(m.xi))
    xs = np.array(xs)
    assert 2.0 < np.max(np.abs(xs)) <= XI_BOUND          # |xi| <~ 2.3 (NOTES)
    assert xs.min() < -1.5 and xs.max() > 1.5            # visits both scrolls


# The double scroll of the default circuit (and of alpha = 15) lies in this box: its extent is
# |x| <= 2.27, |y| <= 0.39, |z| <= 3.64 over 1000 circuit units (Haswell, SkylakeX and Prescott
# kernels alike), |x| within the encoder's XI_BOUND = 2.3 (NOTES); y and z get about 10 % margin.
ATTRACTOR_BOX = np.array([XI_BOUND, 0.5, 4.0])


def _equilibria(params: ChuaParameters) -> np.ndarray:
    """Origin and (+-p, 0, -+p): y = 0, z = -x, x + g(x) = 0 on the outer segment, so
    p = (m1 - m0) / (1 + m1) (1.5 for the defaults)."""
    p = (params.m1 - params.m0) / (1.0 + params.m1)
    return np.array([[0.0, 0.0, 0.0], [p, 0.0, -p], [-p, 0.0, p]])


def _assert_on_the_double_scroll(state0, params: ChuaParameters = P, units: float = 200.0,
                                 clearance: float = 0.0):
    """Properties of a point of the attractor that hold on every machine (the trajectory itself
    does not): inside the box, at least ``clearance`` from the three equilibria, and under further
    integration it stays in the box and keeps switching scrolls: of the time outside the inner
    segment |x| < Bp each scroll takes > 20 %, with > 10 switches in 200 circuit units (500
    trajectories of 200 units, alpha = 15 and 15.6, gave at least 32 % and 18 switches).  Neither
    an equilibrium, nor a one-scroll orbit, nor an escaping trajectory does that.  The attractor
    passes within 0.05 of the equilibria, so a clearance is asked only of a fixed point."""
    state0 = np.asarray(state0, dtype=float)
    assert np.all(np.abs(state0) < ATTRACTOR_BOX)
    assert np.min(np.linalg.norm(_equilibria(params) - state0, axis=1)) > clearance
    unit = ChuaParameters(params.alpha, params.beta, params.m0, params.m1, params.bp, 1.0)
    s, xs = state0, np.empty((int(units / 0.01), 3))
    for k in range(len(xs)):
        s = rk4_step(chua_rhs, 0.0, s, 0.01, unit)
        xs[k] = s
    assert np.all(np.abs(xs) < ATTRACTOR_BOX)
    scroll = np.sign(xs[:, 0])[np.abs(xs[:, 0]) > params.bp]
    assert np.mean(scroll > 0) > 0.2 and np.mean(scroll < 0) > 0.2
    assert np.count_nonzero(np.diff(scroll)) > 10


def test_shipped_master_initial_state_is_on_the_double_scroll():
    """The literal, not a recomputation: its integration is chaotic, so another BLAS kernel or
    CPU would land on another point of the attractor.  It sits 0.8 from the nearest equilibrium
    (neighbouring equilibria are 2.1 apart); 0.5 is asked."""
    _assert_on_the_double_scroll(MASTER_INITIAL_STATE, clearance=0.5)
    assert np.array_equal(attractor_state(P), MASTER_INITIAL_STATE)
    assert np.array_equal(ChuaMaster(ChuaParameters(time_scale=10.0)).state, MASTER_INITIAL_STATE)


def test_integration_reaches_the_attractor_for_any_circuit():
    """Whichever point this machine's arithmetic lands on, it is on the double scroll."""
    _assert_on_the_double_scroll(integrate_to_attractor(P))
    other = ChuaParameters(alpha=15.0)
    assert np.array_equal(attractor_state(other), integrate_to_attractor(other))
    _assert_on_the_double_scroll(attractor_state(other), other)


def test_threshold_derivation_and_value():
    # lc* = -alpha (1 + m0) = alpha / 7 for the double-scroll slopes
    assert coupling_threshold(P) == pytest.approx(15.6 / 7, rel=1e-12)
    assert coupling_threshold(P) == pytest.approx(2.2286, abs=1e-4)
    # the report's 2.14 is the same formula at alpha = 15
    assert coupling_threshold(ChuaParameters(alpha=15.0)) == pytest.approx(2.142857, abs=1e-6)
    # the driven (e_y, e_z) pair: lambda^2 + lambda + beta -> -0.5 +/- 5.27j for any lc
    poles = pecora_carroll_poles(P)
    assert np.allclose(poles.real, -0.5) and np.allclose(np.abs(poles.imag), np.sqrt(27.75))
    assert x_error_contraction_rate(8.0) == pytest.approx(8.0 - 15.6 / 7)


def _reduced_x_error(lc, n_steps=20000, h=1e-3):
    """Slave x equation driven by the master's exact (y, z): the Lyapunov-function setting."""
    unit = ChuaParameters(time_scale=1.0)

    def f(t, s):
        x, y, z, v = s
        return np.array([unit.alpha * (y - x - chua_diode(x)), x - y + z, -unit.beta * y,
                         unit.alpha * (y - v - chua_diode(v)) + lc * (x - v)])
    s = np.concatenate([attractor_state(P), [0.0]])
    s[3] = s[0] + 0.5
    errs = np.empty(n_steps + 1)
    errs[0] = abs(s[0] - s[3])
    for k in range(n_steps):
        s = rk4_step(f, 0.0, s, h)
        errs[k + 1] = abs(s[0] - s[3])
    return errs, h


def test_above_threshold_the_x_error_contracts_at_every_step():
    """lc > lc* makes V = e_x^2 / 2 strictly decreasing (rate >= lc - lc*) -- checked per step."""
    lc = coupling_threshold(P) + 0.5
    errs, h = _reduced_x_error(lc, n_steps=4000)
    ratio = errs[1:] / errs[:-1]
    assert np.all(ratio <= np.exp(-0.5 * (lc - coupling_threshold(P)) * h))


def test_below_threshold_the_x_error_grows_on_the_inner_segment():
    """lc = 0 < lc*: contraction only on average -- there are steps where |e_x| grows."""
    errs, _ = _reduced_x_error(0.0, n_steps=4000)
    assert np.any(errs[1:] > errs[:-1] * (1 + 1e-4))


def test_conditional_lyapunov_exponent_vs_lc():
    lcs = np.array([-4.0, 0.0, coupling_threshold(P), 8.0])
    lam = conditional_lyapunov_exponent(lcs, P, duration_units=100.0)
    assert np.allclose(np.diff(lam) / np.diff(lcs), -1.0)           # lambda = -lc - const
    # the attractor-averaged zero crossing lies below the worst-case bound lc*
    lc_zero = lam[1]                  # lambda(lc) = lambda(0) - lc vanishes at lc = lambda(0)
    assert -3.5 < lc_zero < 0 < coupling_threshold(P)
    assert lam[2] < -2.0 and lam[3] < -8.0      # at and above lc*: decays
    assert lam[0] > 0                            # lc = -4 (well below): conditional instability


def test_sync_above_threshold_within_0_3_s_and_decaying(sync_batch):
    lcs, r = sync_batch
    for j in (0, 1):                      # 1.05 lc* and the default lc = 8
        e03 = sync_error_at_0_3s(r.t, r.xi, r.xi_hat[:, j])
        e06 = sync_error_at(r.t, r.xi, r.xi_hat[:, j], 0.6)
        e12 = sync_error_at(r.t, r.xi, r.xi_hat[:, j], 1.2)
        assert e03 < 1e-2
        assert e06 < e03 / 100 and e12 < 1e-9
    # default lc = 8: a wide margin at 0.3 s, and the rounding floor from 1.4 s to the end.  The
    # error decays at min(1/2, lc - lc*) = 1/2 per circuit unit (25/s) from |e| <= 2.3, so it is
    # 2.3 e^-35 ~ 2e-15 at 1.4 s; after that each link period adds rounding of ~ulp(2.3) = 4.4e-16
    # and contracts by e^-0.025, a floor of at most 4.4e-16 / (1 - e^-0.025) ~ 2e-14 (the batched
    # slave takes another matrix-product kernel than the master, so it need not reach exactly 0).
    assert sync_error_at_0_3s(r.t, r.xi, r.xi_hat[:, 1]) < 1e-3
    assert np.max(r.error[r.t >= 1.4, 1]) < 1e-12


def test_holding_the_received_value_instead_of_the_error_leaves_a_floor():
    """Pitfall: a slave that holds xi_n (not e_n) inside the link period never locks exactly."""
    def value_hold(t, s, xi_n, lc):
        out = chua_rhs(t, s, P)
        out[0] += P.time_scale * lc * (xi_n - s[0])
        out[1] += P.time_scale * (xi_n - s[0])           # Pecora-Carroll drive with the held value
        return out
    master, s, errs = ChuaMaster(P), np.zeros(3), []
    for k in range(1500):
        xi_n = float(master.xi)
        errs.append(abs(xi_n - s[0]))
        s = rk4_advance(value_hold, k * 1e-3, s, 1e-3, 4, xi_n, 8.0)
        master.advance(k * 1e-3, 1e-3, 4)
    assert np.median(errs[1000:]) > 1e-3                # vs exactly 0 with the held error


def test_well_below_threshold_sync_is_much_slower_or_fails(sync_batch):
    lcs, r = sync_batch
    e_default = sync_error_at(r.t, r.xi, r.xi_hat[:, 1], 1.0)
    e_minus2 = sync_error_at(r.t, r.xi, r.xi_hat[:, 2], 1.0)
    e_minus4 = sync_error_at(r.t, r.xi, r.xi_hat[:, 3], 1.0)
    assert e_minus2 > 1e6 * e_default     # conditional exponent -0.74 < 1/2: much slower
    assert e_minus4 > 0.5                 # conditional exponent > 0: no synchronisation


def test_x_only_coupling_fails_at_moderate_gain():
    """NOTES: coupling on x alone (no Pecora-Carroll drive) fails at lc = 8, works at lc = 20."""
    r = simulate_sync(1.0, P, lc=np.array([8.0, 20.0]), coupling='x_only')
    with np.errstate(invalid='ignore'):
        late = r.error[r.t >= 0.9]
    assert np.nanmin(late[:, 0]) > 0.1 or not np.all(np.isfinite(late[:, 0]))
    assert np.max(late[:, 1]) < 1e-3


def test_step_resolution_check():
    check_step_resolution(P, 0.25e-3, 1e-3)                # the loop defaults
    with pytest.raises(ChuaError, match='does not resolve'):
        check_step_resolution(P, 1e-3, 1e-3)               # one RK4 step per link period
    with pytest.raises(ChuaError, match='too long'):
        check_step_resolution(P, 0.25e-3, 5e-3)            # T * scale * lc = 2


def test_bad_parameters_raise():
    with pytest.raises(ChuaError, match='alpha must be finite and > 0'):
        ChuaParameters(alpha=-1.0)
    with pytest.raises(ChuaError, match='time_scale must be finite and > 0'):
        ChuaParameters(time_scale=0.0)
    with pytest.raises(ChuaError, match='coupling'):
        ChuaSlave(P, coupling='bogus')
    with pytest.raises(ChuaError, match='dimension of 3'):
        ChuaMaster(P, state0=(1.0, 2.0))


def test_slave_rhs_innovation_enters_x_and_y_only():
    s = np.array([0.3, 0.1, -0.2])
    slave = ChuaSlave(P, 8.0, s)
    slave.receive(0.3 + 0.01)
    d = slave_rhs(0.0, s, slave.e_held, slave.coupling_vector, P) - chua_rhs(0.0, s, P)
    assert np.allclose(d, P.time_scale * np.array([8.0 * 0.01, 0.01, 0.0]))


def test_a_non_finite_slope_is_named():
    with pytest.raises(ChuaError, match='^Chua slope m0 must be finite, got nan$'):
        ChuaParameters(m0=np.nan)
    with pytest.raises(ChuaError, match='^Chua slope m1 must be finite, got inf$'):
        ChuaParameters(m1=np.inf)


def test_conditional_lyapunov_exponent_is_in_circuit_time_whatever_the_time_scale():
    """lambda(0) = -alpha (1 + <g'(x)>) with the time average taken along the master in circuit
    units; the reference average comes from an independent scipy integration of the textbook
    equations over 300 units (time averages on the attractor agree to a few hundredths)."""
    from scipy.integrate import solve_ivp

    def textbook(_t, s):
        x, y, z = s
        return [P.alpha * (y - x - float(chua_diode(x, P))), x - y + z, -P.beta * y]

    sol = solve_ivp(textbook, (0.0, 300.0), attractor_state(P), t_eval=np.arange(0.0, 300.0, 0.01),
                    rtol=1e-8, atol=1e-10)
    reference = -P.alpha * (1.0 + np.mean(chua_diode_slope(sol.y[0], P)))
    lam = conditional_lyapunov_exponent(np.array([0.0]), P, duration_units=100.0)
    assert lam[0] == pytest.approx(reference, abs=0.25)
