"""The encoded controller's stamp pairing and per-sample update (encoding/core/controller.py)."""
import numpy as np
import pytest

from spacecraft_nodes.core.control import diagonal_observer_gain, pd_gains
from spacecraft_nodes.core.model import continuous_model
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.encoding.core.chua import ChuaSlave
from spacecraft_nodes.encoding.core.continuous_loop import ObserverPD
from spacecraft_nodes.encoding.core.controller import EncodedController
from spacecraft_nodes.encoding.core.encoding import Encoder, EncodingParameters

T = 1e-3
MS = 1_000_000   # one link period in ns


def make(circuits: bool, eps: float = 0.15):
    A, B, _ = continuous_model()
    C = np.asarray(sensor_suite('six').C)
    K = pd_gains([10.0, 12.0, 2.0], 0.1, 0.8)
    observer = ObserverPD(A, B, C, K, diagonal_observer_gain(A, C), np.zeros(6))
    if not circuits:
        return EncodedController(observer, T), K
    slave = ChuaSlave(lc=8.0, state0=np.array([0.1, 0.0, 0.0]))
    encoder = Encoder(EncodingParameters(eps=eps), 0.0, True)
    return EncodedController(observer, T, slave, encoder), K


def test_a_sample_is_used_once_both_parts_are_in_whatever_their_order():
    y = np.array([0.0, 0.0, 0.0, 0.1, -0.05, 0.02])
    a, _ = make(True)
    assert a.offer(0, 'y', y) is None                    # waits for the sync scalar
    first = a.offer(0, 'xi', 0.3)
    b, _ = make(True)
    assert b.offer(0, 'xi', 0.3) is None
    second = b.offer(0, 'y', y)
    assert first is not None and second is not None
    np.testing.assert_array_equal(first.u_tx, second.u_tx)
    assert first.residual == pytest.approx(np.linalg.norm(y))     # x_hat(0) = 0
    # u_tx = (1 + eps xi_hat) u with u = -K x_hat = 0 at the start, xi_hat the slave's x_1 = 0.1
    assert first.xi_hat == pytest.approx(0.1)


def test_the_encoder_scales_the_pd_command_by_one_plus_eps_xi_hat():
    a, K = make(True, eps=0.2)
    y = np.array([0.0, 0.0, 0.0, 0.1, -0.05, 0.02])
    a.offer(0, 'y', y)
    a.offer(0, 'xi', 0.3)
    a.offer(MS, 'xi', 0.3)
    s = a.offer(MS, 'y', y)
    u = -K @ s.x_hat
    np.testing.assert_allclose(s.u_tx, (1 + 0.2 * s.xi_hat) * u, rtol=1e-12)


def test_without_circuits_the_measurement_alone_completes_a_sample_and_old_ones_are_ignored():
    c, K = make(False)
    y = np.array([0.01, 0.0, 0.0, 0.1, 0.0, 0.0])
    s0 = c.offer(0, 'y', y)
    assert s0.xi_hat is None and not s0.guard_active
    np.testing.assert_array_equal(s0.u_tx, -K @ np.zeros(6))
    assert c.offer(2 * MS, 'y', y) is not None
    assert c.offer(MS, 'y', y) is None                     # older than the last one used
    assert c.last_stamp_ns == 2 * MS


def test_a_skipped_sample_propagates_open_loop():
    y = np.array([0.0, 0.0, 0.0, 0.1, 0.0, 0.0])
    skip, _ = make(False)
    skip.offer(0, 'y', y)
    skipped = skip.offer(2 * MS, 'y', y)                  # sample 1 never arrived
    ref, _ = make(False)
    ref.offer(0, 'y', y)
    obs = ref.observer
    obs.advance(0.0, T)                                    # held innovation over [t0, t1)
    obs.nu = np.zeros_like(obs.nu)
    obs.advance(0.0, T)                                    # zero innovation over [t1, t2)
    np.testing.assert_allclose(skipped.x_hat, obs.x_hat, rtol=0, atol=1e-15)
