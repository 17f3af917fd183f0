"""Conversions between contract messages and numpy arrays (no algorithms here).

Times are integer nanoseconds of simulation time; see ``msg_schemas/topics.yaml`` for fields.

Serialised forms (``*_cdr``): the hot topics' messages as the CDR bytes rclpy would send for the
message built by the function of the same name (a publisher sends ``bytes`` as they are), without
building a Python message and having rclpy convert it field by field, which costs several times
more than the packing.  The bytes come from a template built once per layout (message type,
names, frame, number of values; :class:`_Form` says how); each message copies the template and
packs its stamp and values into it.  A subscriber (and the bag) reads the same message either way.
The readers ``*_of_cdr`` take the few fields a hot callback uses straight from the bytes of a raw
subscription (other encodings than little-endian CDR go through rclpy's deserialiser);
:func:`joint_state_of_cdr` and :func:`wrench_stamped_of_cdr` read a whole message into a read-only
view (:class:`JointStateView`, :class:`WrenchStampedView`), which the lockstep hands the nodes in
place of rclpy's message.
"""
from __future__ import annotations

import struct

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

__all__ = ['NS', 'stamp_ns', 'to_time', 'tick_time_ns', 'joint_state', 'joint_values',
           'wrench', 'wrench_torque', 'vector3_stamped', 'vector3_values',
           'joint_state_cdr', 'wrench_cdr', 'vector3_stamped_cdr', 'diagnostic_array_cdr', 'clock_cdr', 'string_cdr', 'message_cdr', 'clock_ns_of_cdr',
           'wrench_of_cdr', 'JointStateView', 'joint_state_of_cdr', 'joint_state_view', 'WrenchStampedView',
           'wrench_stamped_of_cdr', 'wrench_view', 'READERS', 'READERS_BY_TYPE', 'decoder', 'wire_form']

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


# -- serialised forms (module docstring) ----------------------------------------------------------
_STAMP = struct.Struct('<iI')       # builtin_interfaces/Time: int32 sec, uint32 nanosec
_UINT32 = struct.Struct('<I')
#: the zero octets that align to 4 a field at offset ``n`` (``n % 4``: the header is 4 long)
_PADS = tuple(bytes(-n % 4) for n in range(4))
_FORMS_MAX = 512                    # layouts kept (a run has a few dozen)


class _Form:
    """The CDR (little-endian, XCDR1) bytes of one layout, with room for a stamp and n float64.

    Built field by field in message order: a primitive is aligned to its size counted from the end
    of the 4-byte encapsulation header, a string is its uint32 length (NUL included), its bytes and
    the NUL, a sequence its uint32 count and its elements (no alignment when empty).  Padding is
    zero, as on the publish path (``rclpy.serialization.serialize_message`` leaves it undefined and
    may add trailing octets; readers skip both).
    """
    __slots__ = ('_buf', 'stamp_at', 'values_at', 'values', '_pieces')

    def __init__(self):
        self._buf = bytearray(b'\x00\x01\x00\x00')
        self.stamp_at = self.values_at = 0
        self._pieces = None
        self.values = struct.Struct('<0d')

    # -- building the template
    def _align(self, n: int) -> None:
        self._buf += bytes(-(len(self._buf) - 4) % n)

    def octet(self, v: int) -> _Form:
        """A ``byte``/``uint8`` (no alignment)."""
        self._buf.append(v)
        return self

    def uint32(self, v: int) -> _Form:
        buf = self._buf
        buf += _PADS[len(buf) % 4]   # (as _align(4): the header is 4 octets long)
        buf += _UINT32.pack(v)
        return self

    def stamp(self) -> _Form:
        self._align(4)
        self.stamp_at = len(self._buf)
        self._buf += bytes(_STAMP.size)
        return self

    def string(self, s: str) -> _Form:
        raw = s.encode()
        self.uint32(len(raw) + 1)
        self._buf += raw
        self._buf.append(0)
        return self

    def strings(self, items) -> _Form:
        self.uint32(len(items))
        for s in items:
            self.string(s)
        return self

    def float64s(self, n: int, *, sequence: bool, values: bool = False) -> _Form:
        """``n`` float64 (a sequence: with its count); ``values``: the ones :meth:`encode` fills."""
        if sequence:
            self.uint32(n)
        if n:
            self._align(8)
        if values:
            self.values_at, self.values = len(self._buf), struct.Struct(f'<{n}d')
        self._buf += bytes(8 * n)
        return self

    # -- one message
    def encode(self, t_ns: int, values=()) -> bytes:
        if self._pieces is None:   # the template around the stamp and the values (the stamp first)
            buf, s = bytes(self._buf), self.stamp_at
            v = self.values_at if self.values_at else len(buf)     # (no values: all after the stamp)
            self._pieces = (buf[:s], buf[s + _STAMP.size:v], buf[v + self.values.size:])
        before, between, after = self._pieces
        if type(values) is np.ndarray:
            values = values.tolist()
        return b''.join((before, _STAMP.pack(*divmod(int(t_ns), NS)), between,
                         self.values.pack(*values), after))


_forms: dict[tuple, _Form] = {}


def _form(key: tuple, build) -> _Form:
    form = _forms.get(key)
    if form is None:
        if len(_forms) >= _FORMS_MAX:
            _forms.clear()
        form = _forms[key] = build()
    return form


def joint_state_cdr(t_ns: int, names, values, frame_id: str = '') -> bytes:
    """The serialised :func:`joint_state` (same arguments): ``sensor_msgs/JointState``
    {header {stamp, frame_id}, name[], position[], velocity[] (empty), effort[] (empty)}."""
    if type(names) is not tuple:
        names = tuple(names)
    if not hasattr(values, '__len__'):
        values = list(values)
    key = ('JointState', names, frame_id, len(values))
    form = _forms.get(key) or _form(key, lambda: (
        _Form().stamp().string(frame_id).strings(names).float64s(len(values), sequence=True, values=True)
        .float64s(0, sequence=True).float64s(0, sequence=True)))
    return form.encode(t_ns, values)


def wrench_cdr(t_ns: int, torque, frame_id: str = 'body') -> bytes:
    """The serialised :func:`wrench` (same arguments): ``geometry_msgs/WrenchStamped``
    {header {stamp, frame_id}, wrench {force (zero), torque}}."""
    form = _forms.get(('WrenchStamped', frame_id)) or _form(('WrenchStamped', frame_id), lambda: (
        _Form().stamp().string(frame_id).float64s(3, sequence=False)
        .float64s(3, sequence=False, values=True)))
    return form.encode(t_ns, torque)


def vector3_stamped_cdr(t_ns: int, values, frame_id: str = 'body') -> bytes:
    """The serialised :func:`vector3_stamped` (same arguments): ``geometry_msgs/Vector3Stamped``
    {header {stamp, frame_id}, vector}."""
    form = _forms.get(('Vector3Stamped', frame_id)) or _form(('Vector3Stamped', frame_id), lambda: (
        _Form().stamp().string(frame_id).float64s(3, sequence=False, values=True)))
    return form.encode(t_ns, values)


def diagnostic_array_cdr(t_ns: int, statuses) -> bytes:
    """The serialised ``diagnostic_msgs/DiagnosticArray`` of ``statuses`` (each with ``level``,
    ``name``, ``message``, ``hardware_id`` and ``values``, ``(key, value)`` pairs:
    :class:`~spacecraft_nodes.core.diagnostics.Status`), stamped ``t_ns``: {header {stamp,
    frame_id ''}, status[] {byte level, name, message, hardware_id, values[] {key, value}}},
    zero-padded to a multiple of 4 octets, as the middleware pads an unaligned payload on some of
    its paths (an --expose run's recorder received two more zeros than a private run's).

    Built anew for each report (its texts vary; a node reports about once per second)."""
    form = _Form().stamp().string('').uint32(len(statuses))
    for st in statuses:
        form.octet(int(st.level)).string(st.name).string(st.message).string(st.hardware_id)
        form.uint32(len(st.values))
        for key, value in st.values:
            form.string(key).string(value)
    form._align(4)
    return form.encode(t_ns)


def clock_cdr(t_ns: int) -> bytes:
    """The serialised ``rosgraph_msgs/Clock`` of simulation time ``t_ns``."""
    return (_forms.get(('Clock',)) or _form(('Clock',), lambda: _Form().stamp())).encode(t_ns)


_LITTLE_ENDIAN_CDR = b'\x00\x01\x00\x00'


class _Stamp:
    """``builtin_interfaces/Time`` as read from the bytes: ``sec``, ``nanosec``."""
    __slots__ = ('sec', 'nanosec')

    def __init__(self, sec: int, nanosec: int):
        self.sec, self.nanosec = sec, nanosec


class _Header:
    """``std_msgs/Header`` as read from the bytes: ``stamp``, ``frame_id``."""
    __slots__ = ('stamp', 'frame_id')

    def __init__(self, stamp: _Stamp, frame_id: str):
        self.stamp, self.frame_id = stamp, frame_id


class JointStateView:
    """A received ``sensor_msgs/JointState`` read from its serialised form (:func:`joint_state_of_cdr`).

    The fields a callback reads, as an rclpy message has them (``header.stamp.sec``,
    ``header.stamp.nanosec``, ``header.frame_id``, ``name``, ``position``, ``velocity``,
    ``effort``; the sequences as tuples), and ``cdr``, the bytes it was read from, which is what a
    publisher sends when the view is published on (forwarded unchanged): rclpy's deserialiser
    builds a message field by field through its validating setters, several times the cost of
    reading the bytes.  Read-only: build a new message to send other values.
    """
    __slots__ = ('header', 'name', 'position', 'velocity', 'effort', 'cdr')

    def __setattr__(self, name, value):
        raise AttributeError(f'a received JointState is read-only (setting {name!r}); build a new '
                             'message (messages.joint_state)')

    def __repr__(self) -> str:
        return (f'JointStateView(stamp_ns={stamp_ns(self.header.stamp)}, '
                f'frame_id={self.header.frame_id!r}, name={self.name!r}, position={self.position!r}, '
                f'velocity={self.velocity!r}, effort={self.effort!r})')


def _cdr_string(raw, at: int) -> tuple[str, int]:
    at += -(at - 4) % 4
    (n,) = _UINT32.unpack_from(raw, at)
    if n < 1 or at + 4 + n > len(raw):
        raise ValueError(f'string of {n} octets at {at} overruns the message')
    return raw[at + 4:at + 3 + n].decode(), at + 4 + n


def _cdr_float64s(raw, at: int) -> tuple[tuple, int]:
    at += -(at - 4) % 4
    (n,) = _UINT32.unpack_from(raw, at)
    at += 4
    if not n:
        return (), at
    at += -(at - 4) % 8
    if at + 8 * n > len(raw):
        raise ValueError(f'{n} float64 at {at} overrun the message')
    return struct.unpack_from(f'<{n}d', raw, at), at + 8 * n


def joint_state_of_cdr(raw: bytes) -> JointStateView:
    """The serialised ``sensor_msgs/JointState`` ``raw`` as a :class:`JointStateView`.

    Little-endian CDR (XCDR1) read field by field with the alignment :class:`_Form` writes; other
    encodings go through rclpy's deserialiser.  Raises ``ValueError`` for bytes that are not a
    JointState.
    """
    raw = bytes(raw)
    little_endian = raw.startswith(_LITTLE_ENDIAN_CDR)
    for layout in _layouts.get(len(raw), ()) if little_endian else ():
        # a layout read before: only the stamp and the values are new
        if raw.startswith(layout.prefix, 12) and raw.endswith(layout.suffix):
            sec, nanosec = _STAMP.unpack_from(raw, 4)
            return _joint_state_view(raw, sec * NS + nanosec, layout.frame_id, layout.names,
                                     layout.values.unpack_from(raw, layout.values_at), (), ())
    if not little_endian:
        from rclpy.serialization import deserialize_message
        try:
            msg = deserialize_message(raw, JointState)
        except Exception as exc:   # noqa: BLE001 - rclpy raises its own error types
            raise ValueError(f'not a serialised sensor_msgs/JointState: {exc}') from None
        return _joint_state_view(raw, stamp_ns(msg.header.stamp), msg.header.frame_id,
                                 tuple(msg.name), tuple(msg.position), tuple(msg.velocity),
                                 tuple(msg.effort))
    try:
        sec, nanosec = _STAMP.unpack_from(raw, 4)
        frame_id, at = _cdr_string(raw, 12)
        at += -(at - 4) % 4
        (count,) = _UINT32.unpack_from(raw, at)
        at += 4
        names = []
        for _ in range(count):
            name, at = _cdr_string(raw, at)
            names.append(name)
        position, at = _cdr_float64s(raw, at)
        after_values = at
        velocity, at = _cdr_float64s(raw, at)
        effort, at = _cdr_float64s(raw, at)
    except (struct.error, UnicodeDecodeError, ValueError) as exc:
        raise ValueError(f'not a serialised sensor_msgs/JointState: {exc}') from None
    names = tuple(names)
    if not velocity and not effort and at == len(raw):
        _remember(raw, frame_id, names, len(position), after_values)
    return _joint_state_view(raw, sec * NS + nanosec, frame_id, names, position, velocity, effort)


class _Layout:
    """A JointState layout read once (frame, names, number of positions, no velocity or effort):
    the bytes around the stamp and the positions, which the next message of the layout repeats."""
    __slots__ = ('prefix', 'suffix', 'frame_id', 'names', 'values', 'values_at')


_layouts: dict[int, list[_Layout]] = {}   # by message length


def _remember(raw: bytes, frame_id: str, names: tuple, n: int, end: int) -> None:
    if sum(map(len, _layouts.values())) >= _FORMS_MAX:
        _layouts.clear()
    layout = _Layout()
    layout.values = struct.Struct(f'<{n}d')
    layout.values_at = end - layout.values.size
    layout.prefix = raw[12:layout.values_at]       # frame_id, names, count (and its padding)
    layout.suffix = raw[end:]                      # the empty velocity and effort
    layout.frame_id, layout.names = frame_id, names
    _layouts.setdefault(len(raw), []).append(layout)


def _joint_state_view(raw, t_ns, frame_id, names, position, velocity, effort) -> JointStateView:
    view = JointStateView.__new__(JointStateView)
    set_field = object.__setattr__
    set_field(view, 'header', _Header(_Stamp(*divmod(int(t_ns), NS)), frame_id))
    set_field(view, 'name', names)
    set_field(view, 'position', position)
    set_field(view, 'velocity', velocity)
    set_field(view, 'effort', effort)
    set_field(view, 'cdr', raw)
    return view


def joint_state_view(t_ns: int, names, values, frame_id: str = '') -> JointStateView:
    """The message :func:`joint_state` builds (same arguments), as the :class:`JointStateView` a
    subscriber would read from its bytes (:func:`joint_state_cdr`): for a node that passes a new
    message on (a link attacker's), without building an rclpy message."""
    if type(values) is np.ndarray:
        values = values.tolist()
    names, values = tuple(names), tuple(float(v) for v in values)
    return _joint_state_view(joint_state_cdr(t_ns, names, values, frame_id), t_ns, frame_id, names,
                             values, (), ())


class _Vector3:
    """``geometry_msgs/Vector3`` as read from the bytes: ``x``, ``y``, ``z``."""
    __slots__ = ('x', 'y', 'z')

    def __init__(self, x: float, y: float, z: float):
        self.x, self.y, self.z = x, y, z


class _Wrench:
    """``geometry_msgs/Wrench`` as read from the bytes: ``force``, ``torque``."""
    __slots__ = ('force', 'torque')

    def __init__(self, force: _Vector3, torque: _Vector3):
        self.force, self.torque = force, torque


class WrenchStampedView:
    """A received ``geometry_msgs/WrenchStamped`` read from its serialised form
    (:func:`wrench_stamped_of_cdr`): ``header.stamp``, ``header.frame_id``, ``wrench.force``,
    ``wrench.torque`` (``x``, ``y``, ``z``) as an rclpy message has them, and ``cdr``, its bytes
    (sent as they are when the view is published on).  Read-only, as :class:`JointStateView`."""
    __slots__ = ('header', 'wrench', 'cdr')

    def __setattr__(self, name, value):
        raise AttributeError(f'a received WrenchStamped is read-only (setting {name!r}); build a '
                             'new message (messages.wrench)')

    def __repr__(self) -> str:
        f, t = self.wrench.force, self.wrench.torque
        return (f'WrenchStampedView(stamp_ns={stamp_ns(self.header.stamp)}, '
                f'frame_id={self.header.frame_id!r}, force={(f.x, f.y, f.z)}, '
                f'torque={(t.x, t.y, t.z)})')


_SIX_FLOAT64 = struct.Struct('<6d')


def wrench_stamped_of_cdr(raw: bytes) -> WrenchStampedView:
    """The serialised ``geometry_msgs/WrenchStamped`` ``raw`` as a :class:`WrenchStampedView`
    (little-endian CDR read directly, other encodings through rclpy's deserialiser); raises
    ``ValueError`` for bytes that are not one."""
    raw = bytes(raw)
    if not raw.startswith(_LITTLE_ENDIAN_CDR):
        from rclpy.serialization import deserialize_message
        try:
            msg = deserialize_message(raw, WrenchStamped)
        except Exception as exc:   # noqa: BLE001 - rclpy raises its own error types
            raise ValueError(f'not a serialised geometry_msgs/WrenchStamped: {exc}') from None
        f, t = msg.wrench.force, msg.wrench.torque
        return _wrench_stamped_view(raw, stamp_ns(msg.header.stamp), msg.header.frame_id,
                                    (f.x, f.y, f.z, t.x, t.y, t.z))
    try:
        sec, nanosec = _STAMP.unpack_from(raw, 4)
        frame_id, at = _cdr_string(raw, 12)
        at += -(at - 4) % 8
        values = _SIX_FLOAT64.unpack_from(raw, at)
    except (struct.error, UnicodeDecodeError, ValueError) as exc:
        raise ValueError(f'not a serialised geometry_msgs/WrenchStamped: {exc}') from None
    return _wrench_stamped_view(raw, sec * NS + nanosec, frame_id, values)


def _wrench_stamped_view(raw: bytes, t_ns: int, frame_id: str, values) -> WrenchStampedView:
    view = WrenchStampedView.__new__(WrenchStampedView)
    set_field = object.__setattr__
    set_field(view, 'header', _Header(_Stamp(*divmod(int(t_ns), NS)), frame_id))
    set_field(view, 'wrench', _Wrench(_Vector3(*values[:3]), _Vector3(*values[3:])))
    set_field(view, 'cdr', raw)
    return view


def wrench_view(t_ns: int, torque, frame_id: str = 'body') -> WrenchStampedView:
    """The message :func:`wrench` builds (same arguments) as the :class:`WrenchStampedView` a
    subscriber would read from its bytes (:func:`wrench_cdr`)."""
    if type(torque) is np.ndarray:
        torque = torque.tolist()
    x, y, z = (float(v) for v in torque)
    return _wrench_stamped_view(wrench_cdr(t_ns, (x, y, z), frame_id), t_ns, frame_id,
                                (0.0, 0.0, 0.0, x, y, z))


#: The readers of the message types a node receives as views (:func:`decoder`).
READERS = {JointState: joint_state_of_cdr, WrenchStamped: wrench_stamped_of_cdr}
#: The same readers by interface type name, as a bag names its connections' types.
READERS_BY_TYPE = {'sensor_msgs/msg/JointState': joint_state_of_cdr,
                   'geometry_msgs/msg/WrenchStamped': wrench_stamped_of_cdr}
_VIEWS = (JointStateView, WrenchStampedView)


def decoder(msg_class):
    """``decode(raw)``: the received message of type ``msg_class`` from its serialised bytes --
    a view (:class:`JointStateView`, :class:`WrenchStampedView`) for the types in
    :data:`READERS`, else rclpy's deserialiser."""
    if msg_class in READERS:
        return READERS[msg_class]
    from rclpy.serialization import deserialize_message

    def decode(raw, _cls=msg_class):
        return deserialize_message(raw, _cls)
    return decode


def string_cdr(text: str) -> bytes:
    """The serialised ``std_msgs/String`` of ``text``."""
    raw = text.encode()
    return _LITTLE_ENDIAN_CDR + struct.pack('<I', len(raw) + 1) + raw + b'\x00'


def message_cdr(msg) -> bytes:
    """The serialised form of a message object, as a publisher sends it: through the templates
    above for the contract's usual layouts (``JointState`` with positions only, ``WrenchStamped``
    without force, ``Vector3Stamped``, ``String``), otherwise rclpy's ``serialize_message`` (whose padding octets are
    undefined and which may add trailing ones; every reader skips both)."""
    if type(msg) in _VIEWS:
        return msg.cdr
    if type(msg) is JointState and not msg.velocity and not msg.effort:
        return joint_state_cdr(stamp_ns(msg.header.stamp), msg.name, msg.position, msg.header.frame_id)
    if type(msg) is WrenchStamped and not (msg.wrench.force.x or msg.wrench.force.y or msg.wrench.force.z):
        return wrench_cdr(stamp_ns(msg.header.stamp), wrench_torque(msg), msg.header.frame_id)
    if type(msg) is Vector3Stamped:
        return vector3_stamped_cdr(stamp_ns(msg.header.stamp), vector3_values(msg), msg.header.frame_id)
    if type(msg) is String:
        return string_cdr(msg.data)
    from rclpy.serialization import serialize_message
    return serialize_message(msg)


def wire_form(msg):
    """What a publisher hands rclpy for ``msg``: a received view's bytes (:class:`JointStateView`,
    :class:`WrenchStampedView`), any other message (or bytes) as it is."""
    return msg.cdr if type(msg) in _VIEWS else msg


def clock_ns_of_cdr(raw: bytes) -> int:
    """The time (ns) of a serialised ``rosgraph_msgs/Clock``."""
    if raw[:4] != _LITTLE_ENDIAN_CDR:
        from rclpy.serialization import deserialize_message
        return stamp_ns(deserialize_message(raw, Clock).clock)
    sec, nanosec = _STAMP.unpack_from(raw, 4)
    return sec * NS + nanosec


def wrench_of_cdr(raw: bytes) -> tuple[int, np.ndarray]:
    """(stamp in ns, torque) of a serialised ``geometry_msgs/WrenchStamped`` (:func:`wrench_torque`
    of :func:`wrench_stamped_of_cdr`)."""
    view = wrench_stamped_of_cdr(raw)
    return stamp_ns(view.header.stamp), wrench_torque(view)
