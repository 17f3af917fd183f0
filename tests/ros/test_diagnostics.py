"""The network node's link health on /diagnostics (diagnostic_msgs/DiagnosticArray)."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray

from spacecraft_nodes.core.link_health import ERROR, OK, WARN, link_health
from tests.graph_process import GraphProcess
from tests.probe import GraphProbe


def test_link_health_levels():
    assert link_health(0, 0, 0) == (ERROR, 'no message from the source in this period')
    assert link_health(10, 0, 10)[0] == ERROR
    assert link_health(10, 9, 1) == (WARN, '10 % lost (1 of 10)')
    assert link_health(100, 95, 5) == (OK, '95 delivered, 5 of 100 lost')


def _status(array) -> dict:
    out = {}
    for s in array.status:
        values = {kv.key: int(float(kv.value)) for kv in s.values if kv.key != 'mean_latency_ticks'}
        out[s.name] = (s.level[0] if isinstance(s.level, bytes) else s.level, s.message, values)
    return out


def test_a_lossy_uplink_is_a_warning_every_second_of_simulation_time(tmp_path):
    run = GraphProcess('run', 'step_response', '--expose', '--set', 'duration_s=100000',
                       '--set', 'link.uplink.drop_probability=0.5', '--bag', str(tmp_path / 'bag'),
                       '--realtime', '20')
    probe = GraphProbe('diagnostics_viewer')
    arrays: list[DiagnosticArray] = []
    probe.node.create_subscription(DiagnosticArray, '/diagnostics', arrays.append, 100)
    try:
        assert probe.wait(lambda: len(arrays) >= 3, alive=run.alive), run.stderr
    finally:
        probe.close()
        run.interrupt()
    assert run.finish(timeout_s=60) == 130, run.stderr
    for array in arrays[1:3]:        # whole periods (the probe may have joined during the first)
        status = _status(array)
        assert set(status) == {'network: uplink', 'network: downlink'}
        level, message, up = status['network: uplink']
        assert up['period_offered'] == 10                      # 1 s of 0.1-s samples
        assert (level, message) == link_health(up['period_offered'], up['period_delivered'], up['period_dropped'])
        assert up['period_delivered'] + up['period_dropped'] == 10
        assert array.header.stamp.nanosec == 0                 # a whole second of simulation time
    # over the periods seen, about half the uplink is lost: a warning at least once; the downlink is clean
    assert any(_status(a)['network: uplink'][0] in (WARN, ERROR) for a in arrays[1:3])
    assert all(_status(a)['network: downlink'][0] == OK for a in arrays[1:3])
