"""Schemas of the live channels: ROS 2 message definitions in the ``ros2msg`` format.

A Foxglove channel that carries CDR-serialised ROS 2 messages needs the message definition with
every type it depends on, concatenated as rosbag2 and MCAP store them (each dependency after a
line of 80 ``=`` and ``MSG: pkg/Type``).  The definitions come from the Kilted type store of
``rosbags`` (the one the recorder writes bags with), so a live channel and a recorded bag name
the same schema.  No rclpy here.
"""
from __future__ import annotations

from functools import lru_cache

from rosbags.typesys import Stores, TypesysError, get_typestore

__all__ = ['SCHEMA_ENCODING', 'MESSAGE_ENCODING', 'ros2msg_definition']

SCHEMA_ENCODING = 'ros2msg'
MESSAGE_ENCODING = 'cdr'


@lru_cache(maxsize=None)
def _typestore():
    return get_typestore(Stores.ROS2_KILTED)


@lru_cache(maxsize=None)
def ros2msg_definition(msg_type: str) -> str:
    """The ``ros2msg`` definition of ``msg_type`` (e.g. ``sensor_msgs/msg/JointState``).

    Raises ``KeyError`` naming the type when the type store does not know it.
    """
    try:
        text, _ = _typestore().generate_msgdef(msg_type, ros_version=2)
    except (KeyError, TypesysError):
        raise KeyError(f'no ROS 2 message definition for {msg_type!r}') from None
    return text
