"""Conversions between contract messages and numpy arrays (no algorithms here).

Times are integer nanoseconds of simulation time; see ``msg_schemas/topics.yaml`` for fields.
"""
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from sensor_msgs.msg import JointState

__all__ = ['NS', 'stamp_ns', 'to_time', 'tick_time_ns', 'joint_state', 'joint_values',
           'wrench', 'wrench_torque', 'vector3_stamped', 'vector3_values']

NS = 1_000_000_000


def stamp_ns(stamp: Time) -> int:
    return int(stamp.sec) * NS + int(stamp.nanosec)


def to_time(t_ns: int) -> Time:
    return Time(sec=int(t_ns // NS), nanosec=int(t_ns % NS))


def tick_time_ns(tick: int, sample_time_s: float) -> int:
    """Exact simulation time of tick ``k``: ``k * round(Ts * 1e9)`` ns (no float drift)."""
    return int(tick) * int(round(sample_time_s * NS))


def joint_state(t_ns: int, names, values, frame_id: str = '') -> JointState:
    msg = JointState()
    msg.header.stamp = to_time(t_ns)
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = [float(v) for v in values]
    return msg


def joint_values(msg: JointState) -> np.ndarray:
    return np.asarray(msg.position, dtype=float)


def wrench(t_ns: int, torque, frame_id: str = 'body') -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp = to_time(t_ns)
    msg.header.frame_id = frame_id
    msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = (float(v) for v in torque)
    return msg


def wrench_torque(msg: WrenchStamped) -> np.ndarray:
    t = msg.wrench.torque
    return np.array([t.x, t.y, t.z])


def vector3_stamped(t_ns: int, values, frame_id: str = 'body') -> Vector3Stamped:
    msg = Vector3Stamped()
    msg.header.stamp = to_time(t_ns)
    msg.header.frame_id = frame_id
    msg.vector.x, msg.vector.y, msg.vector.z = (float(v) for v in values)
    return msg


def vector3_values(msg: Vector3Stamped) -> np.ndarray:
    return np.array([msg.vector.x, msg.vector.y, msg.vector.z])
