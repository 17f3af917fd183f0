import numpy as np
import pytest

from spacecraft_nodes.core.control import closed_loop_matrix, pd_gains, pd_torque
from spacecraft_nodes.core.model import (AttitudeModel, ModelError, continuous_model, discretize_expm,
                                         discretize_zoh, spectral_radius)


def test_continuous_model_structure_and_nilpotency():
    A_c, B_c, C = continuous_model((10.0, 12.0, 2.0))
    assert np.array_equal(A_c[3:, :3], np.eye(3)) and np.count_nonzero(A_c) == 3
    assert np.allclose(A_c @ A_c, 0.0)
    assert np.allclose(B_c[:3], np.diag([0.1, 1 / 12, 0.5])) and np.allclose(B_c[3:], 0.0)
    assert np.array_equal(C, np.eye(6))


@pytest.mark.parametrize('Ts', [0.1, 0.01, 1.0])
def test_closed_form_zoh_equals_expm_of_augmented_matrix(Ts):
    A_c, B_c, _ = continuous_model((10.0, 12.0, 2.0))
    A_d, B_d = discretize_zoh(A_c, B_c, Ts)
    A_e, B_e = discretize_expm(A_c, B_c, Ts)
    np.testing.assert_allclose(A_d, A_e, atol=1e-14)
    np.testing.assert_allclose(B_d, B_e, atol=1e-14)
    np.testing.assert_allclose(A_d, np.eye(6) + A_c * Ts)
    # per axis a double integrator under a held torque: rate += Ts u / I, angle += Ts^2 u / (2 I)
    J = np.array([10.0, 12.0, 2.0])
    np.testing.assert_allclose(B_d[:3], np.diag(Ts / J), rtol=1e-14)
    np.testing.assert_allclose(B_d[3:], np.diag(Ts**2 / (2 * J)), rtol=1e-14)


def test_closed_form_refuses_non_nilpotent_matrix():
    with pytest.raises(ModelError, match='^A_c is not nilpotent of index 2; the closed-form ZOH'):
        discretize_zoh(np.eye(2), np.ones((2, 1)), 0.1)
    # A_c^2 = 1e-10 is not zero: the two-term series would drop it (tolerance 1e-12)
    almost = np.array([[0.0, 1.0], [1e-10, 0.0]])
    with pytest.raises(ModelError, match='not nilpotent'):
        discretize_zoh(almost, np.ones((2, 1)), 0.1)


@pytest.mark.parametrize('Ts', [0.0, -0.1, float('nan'), float('inf')])
def test_closed_form_refuses_a_bad_sample_time(Ts):
    A_c, B_c, _ = continuous_model()
    with pytest.raises(ModelError, match=r'^sample time must be finite and > 0 s, got '):
        discretize_zoh(A_c, B_c, Ts)


def test_pd_gains_are_inertia_scaled():
    K = pd_gains((10.0, 12.0, 2.0), 0.1, 0.8)
    J = np.array([10.0, 12.0, 2.0])
    np.testing.assert_allclose(K, np.hstack([np.diag(2 * 0.8 * 0.1 * J), np.diag(0.01 * J)]),
                               rtol=1e-14)
    np.testing.assert_allclose(pd_gains(J, 0.2, 0.5), np.hstack([np.diag(0.2 * J), np.diag(0.04 * J)]),
                               rtol=1e-14)


@pytest.mark.parametrize('w_n, zeta', [(0.0, 0.8), (0.1, 0.0), (-0.1, 0.8), (0.1, -0.8), (np.nan, 0.8)])
def test_pd_gains_refuse_a_non_positive_frequency_or_damping(w_n, zeta):
    with pytest.raises(ModelError, match='^natural frequency and damping ratio must be > 0, got '):
        pd_gains((10.0, 12.0, 2.0), w_n, zeta)


def test_closed_loop_spectral_radius_is_0_992_and_identical_per_axis():
    """Per axis, in (rate, angle), with a = K_d / I = 2 zeta w_n and b = K_p / I = w_n^2::

        A_cl = [[1 - Ts a,          -Ts b        ],
                [Ts - Ts^2 a / 2,  1 - Ts^2 b / 2]]

    The eigenvalues are a complex pair (tr^2 < 4 det), so rho = sqrt(det A_cl) = 0.991993 for
    w_n = 0.1 rad/s, zeta = 0.8, Ts = 0.1 s.
    """
    m = AttitudeModel()
    A_cl = closed_loop_matrix(m.A_d, m.B_d, pd_gains(m.inertia))
    Ts, a, b = 0.1, 2 * 0.8 * 0.1, 0.1**2
    axis = np.array([[1 - Ts * a, -Ts * b], [Ts - Ts**2 * a / 2, 1 - Ts**2 * b / 2]])
    for i in range(3):
        np.testing.assert_allclose(A_cl[np.ix_([i, 3 + i], [i, 3 + i])], axis, rtol=1e-13, atol=1e-16)
    off_axis = A_cl.copy()
    for i in range(3):
        off_axis[np.ix_([i, 3 + i], [i, 3 + i])] = 0.0
    assert not off_axis.any()
    assert np.trace(axis)**2 < 4 * np.linalg.det(axis)
    rho = spectral_radius(A_cl)
    assert rho == pytest.approx(np.sqrt(np.linalg.det(axis)), rel=1e-12)
    assert rho == pytest.approx(0.991993, abs=1e-6) and rho < 1
    eig = np.sort_complex(np.linalg.eigvals(A_cl))
    # three identical axes: each eigenvalue appears three times
    assert np.allclose(eig[0::3], eig[1::3]) and np.allclose(eig[1::3], eig[2::3])


def test_pd_torque_sign():
    K = pd_gains((10.0, 12.0, 2.0))
    x = np.zeros(6)
    ref = np.array([0, 0, 0, 0.1, 0, 0])
    assert pd_torque(K, x, ref)[0] > 0  # pushes roll towards a positive reference
    # u = -K_p (phi - phi_ref) - K_d p per axis: K_p = w_n^2 I, K_d = 2 zeta w_n I
    x = np.array([0.01, -0.02, 0.03, 0.2, -0.1, 0.05])
    ref = np.array([0, 0, 0, 0.1, 0.3, -0.2])
    J = np.array([10.0, 12.0, 2.0])
    expected = -(0.01 * J * (x[3:] - ref[3:]) + 2 * 0.8 * 0.1 * J * x[:3])
    np.testing.assert_allclose(pd_torque(K, x, ref), expected, rtol=1e-14)


@pytest.mark.parametrize('bad, message', [
    ((10, 12), r'^inertia must hold 3 principal moments \(Ix, Iy, Iz\), got shape \(2,\)'),
    ((10, -1, 2), r'^principal moments of inertia must be finite and > 0, got \[10.0, -1.0, 2.0\]'),
    ((10, 0, 2), r'^principal moments of inertia must be finite and > 0'),
    ((10, np.nan, 2), r'^principal moments of inertia must be finite and > 0')])
def test_bad_inertia_is_rejected_with_a_sentence(bad, message):
    with pytest.raises(ModelError, match=message):
        AttitudeModel(bad)


def test_a_small_inertia_is_a_valid_inertia():
    m = AttitudeModel((0.5, 0.25, 2.0))
    np.testing.assert_allclose(np.diag(m.B_c[:3]), [2.0, 4.0, 0.5])


def test_the_model_keeps_its_inertia_as_a_tuple_of_floats():
    m = AttitudeModel([10, 12, 2])
    assert m.inertia_kg_m2 == (10.0, 12.0, 2.0) and type(m.inertia_kg_m2) is tuple
    assert all(type(v) is float for v in m.inertia_kg_m2)
    np.testing.assert_array_equal(m.inertia, [10.0, 12.0, 2.0])


def test_the_model_exposes_its_matrices_read_only_at_its_own_sample_time():
    m = AttitudeModel((10.0, 12.0, 2.0), sample_time_s=0.5)
    A_c, B_c, C = continuous_model((10.0, 12.0, 2.0))
    np.testing.assert_array_equal(m.A_c, A_c)
    np.testing.assert_array_equal(m.B_c, B_c)
    np.testing.assert_array_equal(m.C, C)
    np.testing.assert_allclose(m.A_d, np.eye(6) + 0.5 * A_c)
    np.testing.assert_allclose(m.B_d[3:], np.diag(0.125 / np.array([10.0, 12.0, 2.0])))
    for name in ('A_c', 'B_c', 'C', 'A_d', 'B_d'):
        assert not getattr(m, name).flags.writeable, name
