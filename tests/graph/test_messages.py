"""The serialised message forms and readers: rclpy reads what they write, they read what rclpy writes."""
from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from spacecraft_nodes.graph.messages import (
    JointStateView, clock_cdr, clock_ns_of_cdr, decoder, joint_state, joint_state_cdr,
    joint_state_of_cdr, message_cdr, stamp_ns, to_time, wire_form, wrench, wrench_cdr, wrench_of_cdr,
    wrench_stamped_of_cdr, wrench_torque, wrench_view)

# stamps: zero, below a second, exactly a second, a long run; names and frames of every length
# modulo 4, so that every padding of the layout occurs
STAMPS_NS = (0, 1, 999_999_999, 1_000_000_000, 123_456_789_012)
LAYOUTS = ((('gyro_p', 'gyro_q', 'gyro_r', 'angle_phi', 'angle_theta', 'angle_psi'), 'six'),
           (('xi',), 'chua'), ((), ''), (('alarm', 'a', 'bb', 'ccc'), 'obs'), (('x', 'y'), 'body'))


@pytest.mark.parametrize('names, frame_id', LAYOUTS)
def test_joint_state_cdr_reads_back_as_the_message_it_stands_for(names, frame_id):
    rng = np.random.default_rng(3)
    for t_ns in STAMPS_NS:
        values = rng.normal(size=len(names)) * 10.0 ** rng.integers(-300, 300, size=len(names))
        for v in (values, list(values), [float('inf'), -0.0, 5, 1e308, -1e-320][:len(names)]):
            got = deserialize_message(joint_state_cdr(t_ns, names, v, frame_id), JointState)
            assert got == joint_state(t_ns, names, v, frame_id)


def test_joint_state_cdr_takes_any_number_of_values_and_an_iterable():
    got = deserialize_message(joint_state_cdr(5, ['a'], (x for x in (1.0, 2.0, 3.0))), JointState)
    assert got == joint_state(5, ['a'], [1.0, 2.0, 3.0])


@pytest.mark.parametrize('frame_id', ['', 'b', 'body', 'abcde', 'abcdefgh'])
def test_wrench_and_clock_forms_and_readers(frame_id):
    rng = np.random.default_rng(4)
    for t_ns in STAMPS_NS:
        u = rng.normal(size=3)
        assert deserialize_message(wrench_cdr(t_ns, u, frame_id), WrenchStamped) == wrench(t_ns, u, frame_id)
        for raw in (wrench_cdr(t_ns, u, frame_id), serialize_message(wrench(t_ns, u, frame_id))):
            got_ns, got_u = wrench_of_cdr(raw)
            assert got_ns == t_ns
            np.testing.assert_array_equal(got_u, u)
        assert deserialize_message(clock_cdr(t_ns), Clock) == Clock(clock=to_time(t_ns))
        assert clock_ns_of_cdr(clock_cdr(t_ns)) == t_ns
        assert clock_ns_of_cdr(serialize_message(Clock(clock=to_time(t_ns)))) == t_ns


def test_a_wrong_number_of_torque_components_is_refused():
    with pytest.raises(Exception):
        wrench_cdr(0, [1.0, 2.0])


def _same(view, msg) -> bool:
    return (stamp_ns(view.header.stamp) == stamp_ns(msg.header.stamp)
            and view.header.frame_id == msg.header.frame_id and list(view.name) == list(msg.name)
            and [list(getattr(view, f)) for f in ('position', 'velocity', 'effort')]
            == [list(getattr(msg, f)) for f in ('position', 'velocity', 'effort')])


def test_a_joint_state_reads_from_its_bytes_as_rclpy_reads_it():
    """Every layout (names and frames of each length modulo 4, empty and full sequences, non-ASCII
    names), written by rclpy and by the template, read twice (the second read takes the layout
    remembered from the first); a view forwards its own bytes."""
    rng = np.random.default_rng(8)
    for names, frame_id in LAYOUTS + ((('φ', 'θψ'), 'ünï'),):
        for t_ns in STAMPS_NS:
            values = list(rng.normal(size=len(names)))
            for raw in (joint_state_cdr(t_ns, names, values, frame_id),
                        serialize_message(joint_state(t_ns, names, values, frame_id))):
                for _ in range(2):
                    view = joint_state_of_cdr(raw)
                    assert _same(view, deserialize_message(raw, JointState))
                    assert message_cdr(view) == wire_form(view) == raw
            full = joint_state(t_ns, names, values, frame_id)
            full.velocity, full.effort = [1.5, -2.0], [3.25]
            raw = serialize_message(full)
            assert _same(joint_state_of_cdr(raw), full) and _same(joint_state_of_cdr(raw), full)
    assert decoder(JointState) is joint_state_of_cdr
    assert decoder(Clock)(clock_cdr(7)) == Clock(clock=to_time(7))   # other types: rclpy's message


def test_a_received_joint_state_is_read_only_and_bad_bytes_are_refused_with_one_line():
    raw = joint_state_cdr(5, ('a', 'b'), (1.0, 2.0), 'f')
    view = joint_state_of_cdr(raw)
    assert isinstance(view, JointStateView) and view.position == (1.0, 2.0)
    with pytest.raises(AttributeError, match='read-only'):
        view.position = (3.0, 4.0)
    for bad in (b'', b'\x00\x01\x00\x00', raw[:20], raw[:-5], b'\x00\x00\x00\x00' + raw[4:]):
        with pytest.raises(ValueError, match='^not a serialised sensor_msgs/JointState') as err:
            joint_state_of_cdr(bad)
        assert '\n' not in str(err.value)


@pytest.mark.parametrize('frame_id', ['', 'b', 'body', 'abcde', 'abcdefgh'])
def test_a_wrench_reads_from_its_bytes_as_rclpy_reads_it(frame_id):
    rng = np.random.default_rng(9)
    for t_ns in STAMPS_NS:
        full = wrench(t_ns, rng.normal(size=3), frame_id)
        full.wrench.force.x, full.wrench.force.z = 2.5, -1.0
        for msg in (full, wrench(t_ns, rng.normal(size=3), frame_id)):
            raw = serialize_message(msg)
            view = decoder(WrenchStamped)(raw)
            assert stamp_ns(view.header.stamp) == stamp_ns(msg.header.stamp)
            assert view.header.frame_id == frame_id
            for part in ('force', 'torque'):
                got, want = getattr(view.wrench, part), getattr(msg.wrench, part)
                assert (got.x, got.y, got.z) == (want.x, want.y, want.z)
            assert wire_form(view) == message_cdr(view) == raw
        u = rng.normal(size=3)
        made = wrench_view(t_ns, u, frame_id)
        assert made.cdr == wrench_cdr(t_ns, u, frame_id)
        assert np.array_equal(wrench_torque(made), wrench_torque(deserialize_message(made.cdr, WrenchStamped)))
    with pytest.raises(AttributeError, match='read-only'):
        made.wrench = None
    for bad in (b'', wrench_cdr(1, u, frame_id)[:-3]):
        with pytest.raises(ValueError, match='^not a serialised geometry_msgs/WrenchStamped'):
            wrench_stamped_of_cdr(bad)
