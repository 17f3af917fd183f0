"""The octets one link frame carries: a sample time and a vector of float64 values.

``payload = stamp_ns (int64, big-endian) | v_0 | ... | v_{n-1} (IEEE 754 binary64, big-endian)``

A sensor sample carries the suite's channels in suite order (rad/s, rad), a torque command its
three components (N m); the sample time is the ``header.stamp`` of the message it replaces.  The
receiver knows how many values to expect (its sensor suite, or 3), so a payload of any other
length is refused.
"""
from __future__ import annotations

import struct

import numpy as np

__all__ = ['PayloadError', 'pack_sample', 'unpack_sample', 'payload_octets']

_STAMP = struct.Struct('>q')


class PayloadError(ValueError):
    """A payload that is not a sample of the expected size."""


def payload_octets(n_values: int) -> int:
    return _STAMP.size + 8 * n_values


def pack_sample(stamp_ns: int, values) -> bytes:
    v = np.asarray(values, dtype='>f8').ravel()
    return _STAMP.pack(int(stamp_ns)) + v.tobytes()


def unpack_sample(payload: bytes, n_values: int) -> tuple[int, np.ndarray]:
    """``(stamp_ns, values)`` of a payload of exactly ``n_values`` values."""
    if len(payload) != payload_octets(n_values):
        raise PayloadError(f'expected a sample of {n_values} values ({payload_octets(n_values)} octets), '
                           f'got {len(payload)} octets')
    (stamp_ns,) = _STAMP.unpack_from(payload)
    return stamp_ns, np.frombuffer(payload, dtype='>f8', offset=_STAMP.size).astype(float)
