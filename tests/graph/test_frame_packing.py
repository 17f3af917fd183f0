"""A framed run's frames messages: rclpy reads them as ``UInt8MultiArray``; they carry the messages'
own octets, in order; a malformed one is refused with one line; the contract packs only the
nodes' lockstep data topics, and only with the framed flag."""
from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import MultiArrayDimension, String, UInt8MultiArray

from spacecraft_nodes.graph.contract import load_contract
from spacecraft_nodes.graph.frame_packing import (FRAMED_FLAG, FRAMES_TYPE, PackingError, frames_name,
                                                  pack, unpack, unpacking)
from spacecraft_nodes.graph.messages import decoder, joint_state, joint_state_cdr, message_cdr, wrench

MESSAGES = [joint_state_cdr(t, ('gyro_p', 'angle_phi'), (0.1 * t, -t), 'six') for t in range(5)] + [b'', b'x' * 7]


@pytest.mark.parametrize('messages', [[], MESSAGES[:1], MESSAGES])
def test_a_frames_message_is_a_uint8_multiarray_of_the_messages_octets_in_order(messages):
    raw = pack(messages)
    as_ros = deserialize_message(raw, UInt8MultiArray)
    assert as_ros.layout.dim == [] and as_ros.layout.data_offset == 0
    assert unpack(raw) == messages
    # what rclpy itself serialises for the same data is read the same way
    again = serialize_message(UInt8MultiArray(data=bytes(as_ros.data)))
    assert unpack(again) == messages


def test_frames_in_another_encoding_or_with_a_layout_go_through_rclpy():
    msg = UInt8MultiArray(data=pack(MESSAGES)[16:])
    msg.layout.dim = [MultiArrayDimension(label='samples', size=len(MESSAGES), stride=1)]
    assert unpack(serialize_message(msg)) == MESSAGES


@pytest.mark.parametrize('raw, why', [
    (pack(MESSAGES)[:-1], 'announced'),                       # cut short
    (pack([b'abc'])[:16] + b'\x09\x00\x00\x00abc', 'overruns'),  # wrong inner length
    (b'\x00\x01\x00\x00' + bytes(8) + b'\x02\x00\x00\x00ab', 'stray'),
    (b'garbage', 'not a std_msgs/UInt8MultiArray'),
])
def test_a_malformed_frames_message_is_refused_with_one_line(raw, why):
    with pytest.raises(PackingError) as err:
        unpack(raw)
    assert why in str(err.value) and '\n' not in str(err.value)


def test_message_cdr_is_what_a_publisher_sends_and_reads_back():
    cases = [joint_state(123_456_789_012, ('a', 'bb', 'ccc'), (1.0, 2.5, -3.0), 'obs'),
             joint_state(0, (), (), ''), wrench(5_000_000_001, (1.0, -2.0, 3e-300)), String(data='héllo')]
    for msg in cases:
        raw = message_cdr(msg)
        assert deserialize_message(raw, type(msg)) == msg
        assert len(raw) <= len(serialize_message(msg))   # no trailing octets
    # other layouts: rclpy's serialiser
    full = JointState(name=['a'], position=[1.0], velocity=[2.0], effort=[3.0])
    assert deserialize_message(message_cdr(full), JointState) == full
    forced = wrench(1, (0.0, 0.0, 1.0))
    forced.wrench.force.x = 4.0
    assert deserialize_message(message_cdr(forced), WrenchStamped) == forced


def test_the_framed_contract_packs_the_nodes_lockstep_data_topics_only():
    contract = load_contract()
    assert not any(t.packed for t in contract.topics.values())
    framed = contract.resolved([FRAMED_FLAG])
    packed = {name for name, t in framed.topics.items() if t.packed}
    assert {'/plant/measurement', '/controller/torque_cmd', '/plant/state_truth', '/controller/residual',
            '/network/link_stats', '/encoding_detector/alarm', '/uio/residual'} <= packed
    # the driver's topics, commands, the global status topic, infrastructure: never
    assert not packed & {'/clock', '/guidance/attitude_reference', '/plant/command', '/network/command',
                         '/sim/command', '/sim/command_status', '/diagnostics', '/sim/ack', '/sim/roster',
                         '/rosout', '/parameter_events'}
    spec = framed.topic('/plant/measurement')
    assert spec.wire_name == frames_name('plant/measurement') == 'plant/measurement/frames'
    assert spec.wire_class() is UInt8MultiArray and FRAMES_TYPE == 'std_msgs/msg/UInt8MultiArray'
    assert spec.type == 'sensor_msgs/msg/JointState'          # what the bag records
    assert contract.topic('/plant/measurement').wire_name == 'plant/measurement'
    assert FRAMED_FLAG in contract.flags()


def test_a_framed_scenario_turns_the_flag_on():
    from spacecraft_nodes.run.orchestrator import scenario_flags
    from spacecraft_nodes.scenario import load_scenario

    assert FRAMED_FLAG in scenario_flags(load_scenario('stealthy_attack_encoded'))   # ships framed
    assert FRAMED_FLAG not in scenario_flags(load_scenario('stealthy_attack_encoded', ['link.frame_samples=1']))
    assert FRAMED_FLAG not in scenario_flags(load_scenario('step_response'))
    assert load_scenario('step_response').link.framed is False


def test_unpacking_hands_on_each_message_in_order_and_reports_a_broken_frame():
    got, errors = [], []
    raw = unpacking(got.append, on_error=errors.append)
    raw(pack([b'a', b'', b'bcd']))
    assert got == [b'a', b'', b'bcd'] and errors == []
    raw(pack([b'abc'])[:-1])                      # the last message cut short
    assert got == [b'a', b'', b'bcd'] and len(errors) == 1 and isinstance(errors[0], PackingError)
    typed = []
    unpacking(typed.append, decoder(String))(pack([serialize_message(String(data=t)) for t in ('x', 'yz')]))
    assert [m.data for m in typed] == ['x', 'yz']
    # a carried message that does not decode is reported and skipped, the others go on
    states, errors = [], []
    good = [joint_state_cdr(t, ('a',), (float(t),)) for t in (1, 2)]
    unpacking(states.append, decoder(JointState), errors.append)(pack([good[0], b'\x00\x01\x00\x00!', good[1]]))
    assert [s.position for s in states] == [(1.0,), (2.0,)]
    assert len(errors) == 1 and 'message 1 of the frame does not decode' in str(errors[0])
