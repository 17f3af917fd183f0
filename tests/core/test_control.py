"""Gain design: every gain against the property it is designed for."""
import numpy as np
import pytest

from spacecraft_nodes.core.control import (
    DEFAULT_OBSERVER_POLES, _matrix, current_estimator_gain, dare, dare_doubling,
    diagonal_observer_gain, pd_gains, place)
from spacecraft_nodes.core.model import AttitudeModel, continuous_model
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.errors import GainDesignError, ModelError, SpacecraftNodesError

MODEL = AttitudeModel()


def test_pd_gains_give_every_axis_the_design_polynomial():
    K = pd_gains((10.0, 20.0, 40.0), 0.2, 0.7)
    np.testing.assert_allclose(np.diag(K[:, :3]), 2 * 0.7 * 0.2 * np.array([10.0, 20.0, 40.0]))
    np.testing.assert_allclose(np.diag(K[:, 3:]), 0.04 * np.array([10.0, 20.0, 40.0]))
    with pytest.raises(ModelError, match='damping ratio must be > 0'):
        pd_gains((10.0, 10.0, 10.0), 0.1, 0.0)


def test_place_assigns_the_eigenvalues_and_its_dual_gives_an_observer():
    A, B, _ = continuous_model()
    poles = np.array([-1.0, -1.5, -2.0, -0.5, -0.6, -0.7])
    K = place(A, B, poles)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(A - B @ K).real), np.sort(poles),
                               rtol=1e-8)
    C = sensor_suite('six').C
    L = place(A.T, C.T, poles).T
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(A - L @ C).real), np.sort(poles),
                               rtol=1e-8)
    with pytest.raises(GainDesignError, match='poles must be 6 finite numbers'):
        place(A, B, [-1.0])
    with pytest.raises(GainDesignError, match='cannot place'):
        place(A, B[:, :1], [-1.0] * 6)              # one input cannot repeat a pole six times


def test_dare_solvers_agree_and_satisfy_the_equation():
    a, b = MODEL.A_d.T / 0.9, sensor_suite('six').C.T
    q, r = np.eye(6), np.eye(6)
    X = dare(a, b, q, r)
    np.testing.assert_allclose(X, dare(a, b, q, r, 'scipy'), rtol=1e-9, atol=1e-12)
    rhs = a.T @ X @ a - a.T @ X @ b @ np.linalg.solve(r + b.T @ X @ b, b.T @ X @ a) + q
    np.testing.assert_allclose(X, rhs, rtol=1e-9, atol=1e-10)
    assert dare_doubling(MODEL.A_d.T / 0.9, np.eye(6)[:3].T, np.eye(6), np.eye(3)) is None
    with pytest.raises(GainDesignError, match="'doubling' or 'scipy'"):
        dare(a, b, q, r, 'schur')


def test_current_estimator_gain_keeps_every_error_pole_inside_the_radius():
    C = sensor_suite('nine').C
    for rows in ([3, 4, 5], [0, 3, 4, 5], [1, 2, 5, 6, 7, 8], list(range(9))):
        for rho in (1.0, 0.9, 0.6):
            fast = current_estimator_gain(MODEL.A_d, C[rows], rho)
            ref = current_estimator_gain(MODEL.A_d, C[rows], rho, riccati_solver='scipy')
            np.testing.assert_allclose(fast, ref, rtol=1e-9, atol=1e-12)
            F = (np.eye(6) - fast @ C[rows]) @ MODEL.A_d
            assert np.max(np.abs(np.linalg.eigvals(F))) < rho
    with pytest.raises(GainDesignError, match='observable'):
        current_estimator_gain(MODEL.A_d, np.eye(6)[:3])          # rate gyros alone
    with pytest.raises(GainDesignError, match='decay_radius'):
        current_estimator_gain(MODEL.A_d, np.eye(6), 1.5)
    with pytest.raises(GainDesignError, match='C must have shape'):
        current_estimator_gain(MODEL.A_d, np.eye(5))


def test_diagonal_observer_gain_places_the_poles_exactly():
    A, _, _ = continuous_model()
    for suite in ('six', 'nine'):
        C = np.asarray(sensor_suite(suite).C)
        L = diagonal_observer_gain(A, C)
        assert np.allclose(A - L @ C, np.diag(DEFAULT_OBSERVER_POLES), atol=1e-12)
    with pytest.raises(GainDesignError, match='finite negative reals'):
        diagonal_observer_gain(A, np.eye(6), poles=(1.0,) * 6)
    with pytest.raises(GainDesignError, match='full column rank'):
        diagonal_observer_gain(A, np.eye(6)[:3])


def test_every_gain_error_is_a_project_error():
    assert issubclass(GainDesignError, SpacecraftNodesError)
    assert issubclass(GainDesignError, ValueError)


def test_shape_and_finiteness_errors_name_the_argument_and_the_expected_shape():
    with pytest.raises(GainDesignError, match=r'^C must have shape \(n, 6\), got \(5, 5\)$'):
        current_estimator_gain(MODEL.A_d, np.eye(5))
    with pytest.raises(GainDesignError, match=r'^A must have shape \(6, m\), got \(5, 5\)$'):
        _matrix('A', np.eye(5), rows=6)
    with pytest.raises(GainDesignError, match=r'^A has non-finite entries$'):
        current_estimator_gain(np.full((6, 6), np.nan), np.eye(6))
    with pytest.raises(GainDesignError, match=r'^C must have shape \(n, 6\), got \(3, 5\)$'):
        diagonal_observer_gain(continuous_model()[0], np.ones((3, 5)))


def test_bad_radius_and_weights_are_refused_with_their_names():
    with pytest.raises(GainDesignError,
                       match=r'decay_radius must lie in \(0, 1\] \(a Schur error bound\), got 0.0'):
        current_estimator_gain(MODEL.A_d, np.eye(6), 0.0)
    with pytest.raises(GainDesignError, match='^measurement_weight must be finite and > 0, got 0'):
        current_estimator_gain(MODEL.A_d, np.eye(6), measurement_weight=0.0)
    with pytest.raises(GainDesignError, match='^process_weight must be finite and > 0, got -1'):
        current_estimator_gain(MODEL.A_d, np.eye(6), process_weight=-1.0)
    with pytest.raises(GainDesignError,
                       match='^diagonal_observer_gain needs C with full column rank$'):
        diagonal_observer_gain(continuous_model()[0], np.eye(6)[:5])


def test_doubling_solves_the_dare_without_scipy(monkeypatch):
    import spacecraft_nodes.core.control as control

    def no_scipy(*_args, **_kwargs):
        raise AssertionError('the doubling solver should not fall back to scipy here')

    a, b = MODEL.A_d.T / 0.9, sensor_suite('six').C.T
    q, r = np.eye(6), np.eye(6)
    X_ref = dare(a, b, q, r, 'scipy')
    monkeypatch.setattr(control, 'solve_discrete_are', no_scipy)
    X = dare(a, b, q, r)
    np.testing.assert_allclose(X, X_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(dare_doubling(a, b, q, r), X_ref, rtol=1e-9, atol=1e-12)


def test_a_gain_whose_error_poles_leave_the_radius_is_refused(monkeypatch):
    import spacecraft_nodes.core.control as control
    # a zero Riccati solution gives L = 0, so the error matrix is A_d itself (spectral radius 1)
    monkeypatch.setattr(control, 'dare', lambda *args: np.zeros((6, 6)))
    with pytest.raises(GainDesignError, match=r'error pole at \|z\| = 1.0000, outside the '
                                              r'requested radius 0.6'):
        current_estimator_gain(MODEL.A_d, np.eye(6), 0.6)
