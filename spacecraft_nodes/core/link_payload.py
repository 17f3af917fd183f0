"""What a link frame carries: the sample time in its primary header, the values in its data field.

``primary header = stamp_ns`` (int64, big-endian: the sample time, read by the network to slot the
frame, authenticated by the MAC) and ``payload = v_0 | ... | v_{n-1}`` (IEEE 754 binary64,
big-endian: encrypted).  A sensor frame carries the suite's channels in suite order (rad/s, rad), a
torque frame the command's three components (N m); the sample time is the ``header.stamp`` of the
message the frame replaces.  The receiver knows how many values to expect (its sensor suite, or 3),
so a payload of any other length is refused.
"""
from __future__ import annotations

import struct

import numpy as np

__all__ = ['TIME_HEADER_OCTETS', 'PayloadError', 'time_header', 'frame_time_ns', 'pack_values',
           'unpack_values', 'payload_octets']

_STAMP = struct.Struct('>q')
TIME_HEADER_OCTETS = _STAMP.size


class PayloadError(ValueError):
    """A frame or payload that is not a sample of the expected size."""


def time_header(stamp_ns: int) -> bytes:
    return _STAMP.pack(int(stamp_ns))


def frame_time_ns(frame: bytes) -> int:
    """The sample time in a frame's primary header (what the network may read)."""
    if len(frame) < TIME_HEADER_OCTETS:
        raise PayloadError(f'a frame starts with a {TIME_HEADER_OCTETS}-octet time header, got {len(frame)} octets')
    return _STAMP.unpack_from(frame)[0]


def payload_octets(n_values: int) -> int:
    return 8 * n_values


def pack_values(values) -> bytes:
    return np.asarray(values, dtype='>f8').ravel().tobytes()


def unpack_values(payload: bytes, n_values: int) -> np.ndarray:
    """The ``n_values`` float64 values of a payload of exactly that size."""
    if len(payload) != payload_octets(n_values):
        raise PayloadError(f'expected {n_values} values ({payload_octets(n_values)} octets), '
                           f'got {len(payload)} octets')
    return np.frombuffer(payload, dtype='>f8').astype(float)
