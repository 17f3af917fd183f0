"""Stamp pairing in front of the UIO (spacecraft_nodes.fault_diagnosis.core.stream): order, losses, staleness."""
import numpy as np
import pytest

from spacecraft_nodes.fault_diagnosis.core.robustness import simulate_closed_loop
from spacecraft_nodes.fault_diagnosis.core.uio import UIOError, UnknownInputObserver
from spacecraft_nodes.fault_diagnosis.core.stream import UIOStream

TS_NS = 100_000_000


@pytest.fixture(scope='module')
def run():
    return simulate_closed_loop(20.0, seed=2, uio_x0=np.zeros(6), uio_x0_sigma=1e-9)


def stream():
    return UIOStream(UnknownInputObserver(x0=np.zeros(6), x0_sigma=1e-9), 0.1)


def test_inputs_in_any_order_give_the_outputs_of_step_in_sample_order(run):
    s = stream()
    out = []
    for k in range(len(run.time_s)):
        # y(k) and u(k-1) arrive in the same tick, in either order; u(k) one tick after y(k)
        if k % 2:
            out += s.measurement(k * TS_NS, run.y[k])
            if k:
                out += s.torque((k - 1) * TS_NS, run.u[k - 1])
        else:
            if k:
                out += s.torque((k - 1) * TS_NS, run.u[k - 1])
            out += s.measurement(k * TS_NS, run.y[k])
    assert [o.tick for o in out] == list(range(len(run.time_s) - 1))   # the last waits for u
    np.testing.assert_array_equal(np.array([o.step.a_hat for o in out]), run.a_hat[:-1])
    np.testing.assert_array_equal(np.array([o.step.residual for o in out]), run.residual[:-1])


def test_a_lost_measurement_is_bridged_by_prediction_and_a_lost_torque_is_held(run):
    s = stream()
    out = []
    for k in range(60):
        if k != 20:
            out += s.measurement(k * TS_NS, run.y[k])
        if k and k - 1 != 30:
            out += s.torque((k - 1) * TS_NS, run.u[k - 1])
    ticks = [o.tick for o in out]
    assert 20 not in ticks and ticks == [k for k in range(59) if k != 20]
    assert s.lost_measurements == 1 and s.lost_torques == 1
    # the prediction through the gap keeps the estimate on the loop (noise level)
    x_hat = {o.tick: o.step.x_hat for o in out}
    np.testing.assert_allclose(x_hat[40], run.x_hat[40], atol=2e-4)


def test_stale_and_malformed_inputs_are_refused():
    s = stream()
    s.measurement(0, np.zeros(6))
    s.torque(0, np.zeros(3))
    assert s.next_tick == 1
    assert s.measurement(0, np.zeros(6)) == [] and s.stale == 1
    with pytest.raises(UIOError, match='6 values'):
        s.measurement(TS_NS, np.zeros(5))
    with pytest.raises(UIOError, match='finite torques'):
        s.torque(TS_NS, [0.0, np.nan, 0.0])
    with pytest.raises(UIOError, match='without Inf'):
        s.measurement(TS_NS, [np.inf] + [0.0] * 5)
