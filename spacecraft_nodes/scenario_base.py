"""Shared building blocks of the scenario schema (pydantic), imported by every layer's section.

A layer describes its part of a scenario in a module of its own (``scenario_<layer>.py``) with
models derived from :class:`Strict`; :mod:`spacecraft_nodes.scenario` assembles them.
"""
from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, ValidationError
from spacecraft_nodes.errors import ScenarioError

__all__ = ['ScenarioError', 'Strict', 'Finite', 'NonNegative', 'Positive', 'Probability', 'Vec3',
           'PositiveVec3', 'DEG', 'one_line_error']

DEG = math.pi / 180.0


class Strict(BaseModel):
    """No unknown keys, no silent type coercion (a string is never a number), immutable."""

    model_config = ConfigDict(extra='forbid', strict=True, frozen=True)


Finite = Annotated[float, Field(allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
Probability = Annotated[float, Field(ge=0.0, le=1.0)]
Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
PositiveVec3 = Annotated[list[Positive], Field(min_length=3, max_length=3)]


def one_line_error(exc: ValidationError, prefix: str = '', skip=(), more: bool = False) -> str:
    """``<prefix>field.path: message (got value)`` of the first error, on one line.

    ``skip`` drops location parts (e.g. the tags of a discriminated union); ``more`` appends
    ``[and N more errors]``.  The offending value is shown truncated to 60 characters.
    """
    errors = exc.errors()
    err = errors[0]
    loc = '.'.join(str(p) for p in err['loc'] if p not in skip) or '(top level)'
    msg = 'unknown field' if err['type'] == 'extra_forbidden' else err['msg']
    got = '' if err['type'] in ('missing', 'extra_forbidden') else f' (got {repr(err.get("input"))[:60]})'
    extra = len(errors) - 1
    suffix = f' [and {extra} more error{"s" if extra > 1 else ""}]' if more and extra else ''
    return f'{prefix}{loc}: {msg}{got}{suffix}'


def shipped_names(folder: str) -> list[str]:
    """The names of the YAML files shipped in the package's ``folder`` (``scenarios``, ``campaigns``)."""
    root = resources.files('spacecraft_nodes') / folder
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith('.yaml'))


def shipped_file(folder: str, name_or_path) -> Path | None:
    """``name_or_path`` if it is an existing file, else the shipped ``folder/<name>.yaml``, else None."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    shipped = resources.files('spacecraft_nodes') / folder / f'{name_or_path}.yaml'
    return Path(str(shipped)) if shipped.is_file() else None
