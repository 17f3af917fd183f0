"""What sensor faults and sensor attacks share in the scenario schema: a typed signal on a channel.

A fault (``scenario_faults.FaultSpec``) and an attack (``scenario_sse.SensorAttackSpec``) both
name a ``type``, a ``sensor`` (1-based number or channel name), an optional ``start_s``/``end_s``
window and exactly one degree-based magnitude whose unit must match the channel's
(``*_deg`` for channels in rad, ``*_deg_s`` for rate gyros in rad/s).  :class:`ChannelSignalSpec`
checks that once, from per-type tables the subclass declares; every error is a one-error pydantic
``ValidationError`` at the offending field, so the scenario loader prints one line naming it.
"""
from __future__ import annotations

from typing import Any, ClassVar, Sequence

from pydantic import ValidationError
from pydantic_core import InitErrorDetails, PydanticCustomError

from spacecraft_nodes.scenario_base import Strict

__all__ = ['fail', 'known_channel_units', 'ChannelSignalSpec']


def fail(loc: Sequence, message: str, value: Any, kind: str = 'channel_signal'):
    """Raise a one-error ValidationError at ``loc`` (pydantic prefixes the outer location)."""
    raise ValidationError.from_exception_data('channel signal', [InitErrorDetails(
        type=PydanticCustomError(kind, message), loc=tuple(loc), input=value)])


def known_channel_units() -> dict[str, str]:
    """Channel name -> SI unit, over every sensor suite."""
    from spacecraft_nodes.core.sensors import SENSOR_SUITES, sensor_suite

    out = {}
    for name in SENSOR_SUITES:
        suite = sensor_suite(name)
        out.update(zip(suite.channel_names, suite.units))
    return out


class ChannelSignalSpec(Strict):
    """Base of the per-channel signal specs.  Subclasses set the tables and call
    :meth:`check_type_fields` from their ``model_validator(mode='after')``.

    ``MAGNITUDE_FIELDS[type]``: the pair (rad-channel field, rad/s-channel field), exactly one of
    which must be given (empty: none); ``REQUIRED_FIELDS`` / ``OPTIONAL_FIELDS[type]``: the other
    fields of that type; ``CHANNEL_UNIT[field]``: the channel unit a magnitude field is for.
    """

    NOUN: ClassVar[str] = 'signal'
    MAGNITUDE_FIELDS: ClassVar[dict[str, tuple[str, ...]]] = {}
    REQUIRED_FIELDS: ClassVar[dict[str, tuple[str, ...]]] = {}
    OPTIONAL_FIELDS: ClassVar[dict[str, tuple[str, ...]]] = {}
    CHANNEL_UNIT: ClassVar[dict[str, str]] = {}

    @classmethod
    def type_fields(cls) -> tuple[str, ...]:
        """Every field that belongs to some type (the others are common to all types)."""
        return tuple(dict.fromkeys(f for t in cls.MAGNITUDE_FIELDS for f in cls._allowed(t)))

    @classmethod
    def _allowed(cls, kind: str) -> tuple[str, ...]:
        return (cls.MAGNITUDE_FIELDS[kind] + cls.REQUIRED_FIELDS.get(kind, ())
                + cls.OPTIONAL_FIELDS.get(kind, ()))

    @property
    def magnitude_field(self) -> str | None:
        return next((f for f in self.MAGNITUDE_FIELDS[self.type] if getattr(self, f) is not None), None)

    def check_type_fields(self) -> None:
        """Fields of another type, a missing or doubled magnitude, missing required fields, and
        an ``end_s`` not after ``start_s`` are rejected, naming the field."""
        kind, noun = self.type, self.NOUN
        allowed = self._allowed(kind)
        for name in self.type_fields():
            value = getattr(self, name)
            if value is not None and name not in allowed:
                fail((name,), f'not a field of a {kind} {noun} (its fields: '
                     f'{", ".join(allowed) or "none besides sensor, start_s, end_s"})', value)
        magnitudes = self.MAGNITUDE_FIELDS[kind]
        given = [f for f in magnitudes if getattr(self, f) is not None]
        if magnitudes and not given:
            a, b = magnitudes
            fail((a,), f'a {kind} {noun} needs {a} (channels in rad: angle, summation, compact) '
                 f'or {b} (rate gyros, rad/s)', None, 'missing')
        if len(given) > 1:
            fail((given[1],), f'give only one of {given[0]} and {given[1]}', getattr(self, given[1]))
        for name in self.REQUIRED_FIELDS.get(kind, ()):
            if getattr(self, name) is None:
                article = 'an' if kind[0] in 'aeiou' else 'a'
                fail((name,), f'{article} {kind} {noun} needs {name}', None, 'missing')
        if self.end_s is not None and self.start_s is not None and not self.end_s > self.start_s:
            fail(('end_s',), f'must be later than start_s ({self.start_s})', self.end_s)
