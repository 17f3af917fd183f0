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


def test_closed_form_refuses_non_nilpotent_matrix():
    with pytest.raises(ModelError, match='nilpotent'):
        discretize_zoh(np.eye(2), np.ones((2, 1)), 0.1)


def test_pd_gains_are_inertia_scaled():
    K = pd_gains((10.0, 12.0, 2.0), 0.1, 0.8)
    assert np.allclose(np.diag(K[:, :3]), 2 * 0.8 * 0.1 * np.array([10, 12, 2]))
    assert np.allclose(np.diag(K[:, 3:]), 0.01 * np.array([10, 12, 2]))


def test_closed_loop_spectral_radius_is_0_992_and_identical_per_axis():
    m = AttitudeModel()
    A_cl = closed_loop_matrix(m.A_d, m.B_d, pd_gains(m.inertia))
    rho = spectral_radius(A_cl)
    assert rho == pytest.approx(0.992, abs=5e-4) and rho < 1
    eig = np.sort_complex(np.linalg.eigvals(A_cl))
    # three identical axes: each eigenvalue appears three times
    assert np.allclose(eig[0::3], eig[1::3]) and np.allclose(eig[1::3], eig[2::3])


def test_pd_torque_sign():
    K = pd_gains((10.0, 12.0, 2.0))
    x = np.zeros(6)
    ref = np.array([0, 0, 0, 0.1, 0, 0])
    assert pd_torque(K, x, ref)[0] > 0  # pushes roll towards a positive reference


@pytest.mark.parametrize('bad', [(10, 12), (10, -1, 2), (10, np.nan, 2)])
def test_bad_inertia_is_rejected_with_a_sentence(bad):
    with pytest.raises(ModelError, match='inertia'):
        AttitudeModel(bad)
