"""Shared building blocks of the scenario schema (pydantic), imported by every layer's section.

A layer describes its part of a scenario in a module of its own (``scenario_<layer>.py``) with
models derived from :class:`Strict`; :mod:`spacecraft_nodes.scenario` assembles them.
"""
from __future__ import annotations

import math
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

__all__ = ['ScenarioError', 'Strict', 'Finite', 'NonNegative', 'Positive', 'Probability', 'Vec3',
           'PositiveVec3', 'DEG']

DEG = math.pi / 180.0


class ScenarioError(ValueError):
    """A scenario that cannot be run; the message is one line naming the file and field."""


class Strict(BaseModel):
    """No unknown keys, no silent type coercion (a string is never a number), immutable."""

    model_config = ConfigDict(extra='forbid', strict=True, frozen=True)


Finite = Annotated[float, Field(allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
Probability = Annotated[float, Field(ge=0.0, le=1.0)]
Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
PositiveVec3 = Annotated[list[Positive], Field(min_length=3, max_length=3)]
