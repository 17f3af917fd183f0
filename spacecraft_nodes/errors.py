"""The project's exceptions, in one hierarchy, and the one argument validator.

Every error a user can cause (a bad scenario, bag, command, parameter or argument) derives from
:class:`SpacecraftNodesError`, itself a ``ValueError``: the command line catches that one class,
prints its one-line message and exits with status 2, and a running node catches it, logs it and
keeps running.  The classes are grouped by the part of the system whose input they reject; each
module re-exports the errors it raises, so ``from spacecraft_nodes.core.model import ModelError``
and ``from spacecraft_nodes.errors import ModelError`` name the same class.

This module imports nothing from the project, so every module (core, layers, graph, run) can use
it without an import cycle.
"""
from __future__ import annotations

import math
from typing import Any

__all__ = [
    'SpacecraftNodesError', 'finite_number',
    # core
    'ModelError', 'GainDesignError', 'IntegratorError', 'DetectorError',
    # scenario, graph, run, bags, figures
    'ScenarioError', 'ContractError', 'CommandError', 'BagError', 'BagDirError', 'BagWriteError', 'ReplayError',
    'PlotError',
    # encoding layer
    'ChuaError', 'EncodingError', 'EncodingGuardError', 'AttackError', 'LoopConfigError',
    'MetricsError',
    # fault-diagnosis layer
    'FaultError', 'UIOError', 'FaultMetricsError',
    # secure-estimation layer
    'ObservabilityError', 'SensorAttackError', 'SecureEstimatorError', 'ObserverDesignError',
    'SSEMetricsError', 'SweepError',
    # live view
    'LiveViewError',
]


class SpacecraftNodesError(ValueError):
    """Base of every error a user must correct; its message is one sentence naming the input."""


# -- core ------------------------------------------------------------------------------------

class ModelError(SpacecraftNodesError):
    """Raised for a model argument a user must correct (shape, sign, non-finite value)."""


class GainDesignError(ModelError):
    """Raised when a gain cannot be designed for the given matrices and targets
    (:mod:`spacecraft_nodes.core.control`): wrong shapes, non-finite entries, an unobservable or
    uncontrollable pair, or poles that cannot be placed."""


class IntegratorError(SpacecraftNodesError):
    """Raised for a step size or sub-step count a user must correct."""


class DetectorError(SpacecraftNodesError):
    """Raised for a detector argument a user must correct (shape, sign, non-finite value)."""


# -- scenario, graph, run, bags, figures -------------------------------------------------------

class ScenarioError(SpacecraftNodesError):
    """A scenario that cannot be run; the message is one line naming the file and field."""


class ContractError(SpacecraftNodesError):
    """The contract file is malformed, or a node used a topic the contract does not give it."""


class CommandError(SpacecraftNodesError):
    """A command that cannot be applied; the message is the reason sent back on the status topic."""


class BagError(SpacecraftNodesError):
    """The path is not a readable rosbag2 directory of this project."""


class BagDirError(SpacecraftNodesError):
    """A bag directory cannot be created (exists already, unwritable, under a file)."""


class BagWriteError(SpacecraftNodesError):
    """The bag of a running graph cannot be written (the disk is full, an I/O error): the run
    ends, and what reached the disk is kept (``spacecraft bag recover`` if it was not closed)."""


class ReplayError(SpacecraftNodesError):
    """The bag cannot be replayed as asked (one line, names the problem)."""


class PlotError(SpacecraftNodesError):
    """Raised for plot inputs of inconsistent shape."""


# -- encoding layer --------------------------------------------------------------------------

class ChuaError(SpacecraftNodesError):
    """Raised for a Chua parameter, coupling or step size a user must correct."""


class EncodingError(SpacecraftNodesError):
    """Raised for an encoding argument a user must correct (shape, sign, non-finite value)."""


class EncodingGuardError(EncodingError):
    """Raised for an encoding depth ``eps`` the guard cannot support on the attractor."""


class AttackError(SpacecraftNodesError):
    """Raised for an attack parameter a user must correct."""


class LoopConfigError(SpacecraftNodesError):
    """Raised for a loop configuration a user must correct."""


class MetricsError(SpacecraftNodesError):
    """Raised for arrays that cannot be scored (shape mismatch, empty window)."""


# -- fault-diagnosis layer -------------------------------------------------------------------

class FaultError(SpacecraftNodesError):
    """Raised for a fault specification a user must correct (kind, times, magnitude, channel)."""


class UIOError(SpacecraftNodesError):
    """Raised for an observer argument a user must correct (shape, rank, non-finite value)."""


class FaultMetricsError(SpacecraftNodesError):
    """Raised for inconsistent scoring inputs (shapes, unknown channels, non-finite values)."""


# -- secure-estimation layer -----------------------------------------------------------------

class ObservabilityError(SpacecraftNodesError):
    """Raised for an argument of the observability analysis a user must correct."""


class SensorAttackError(SpacecraftNodesError):
    """Raised for an attack definition or input a user must correct."""


class SecureEstimatorError(SpacecraftNodesError):
    """Raised for an estimator argument or measurement a user must correct."""


class ObserverDesignError(SecureEstimatorError, GainDesignError):
    """Raised when no Schur-stable observer gain can be computed for a sensor subset."""


class SSEMetricsError(SpacecraftNodesError):
    """Raised for metric inputs a user must correct (shapes, empty windows, sensor numbers)."""


class SweepError(SpacecraftNodesError):
    """Raised for a closed-loop or sweep setting a user must correct."""


# -- live view -----------------------------------------------------------------------------------
class LiveViewError(SpacecraftNodesError):
    """The live view or a demo page cannot do what was asked (a port taken, a control the
    running graph cannot carry out)."""


# -- argument validation ---------------------------------------------------------------------

def finite_number(value: Any, name: str, error: type[SpacecraftNodesError] = SpacecraftNodesError,
                  *, allow_none: bool = False, allow_inf: bool = False) -> float | None:
    """``float(value)`` if it is a finite real number, else raise ``error`` naming ``name``.

    Parameters
    ----------
    value : object
        The user's input; ``bool`` is rejected (``True`` is not a magnitude).
    name : str
        The field's name as the user wrote it, used in the message.
    error : type of SpacecraftNodesError
        The class to raise (the caller's own error).
    allow_none : bool
        Return ``None`` for ``None`` instead of raising ``"<name> is required"``.
    allow_inf : bool
        Accept ``+inf`` (an open end time); NaN and ``-inf`` are always rejected.

    Example
    -------
    >>> finite_number('2.5', 'start_s')
    2.5
    """
    if value is None:
        if allow_none:
            return None
        raise error(f'{name} is required')
    if isinstance(value, bool):
        raise error(f'{name} must be a number, got {value!r}')
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise error(f'{name} must be a number, got {value!r}') from None
    if math.isnan(number) or (math.isinf(number) and not (allow_inf and number > 0)):
        raise error(f'{name} must be a finite number, got {value!r}')
    return number
