"""The layers of the testbed and the one loader that reads their declarations.

A layer is a package (``encoding/``, ``fault_diagnosis/``, ``secure_estimation/``) whose
``layer.py`` defines one :class:`Layer` record: its scenario sections and cross-section check,
the ROS parameters it adds to each role, its hooks in the base nodes, its live-command kinds,
its analysis section, figures, sweeps and subcommands.  :func:`layers` imports them, in the
order listed (the order of the scenario sections, hooks and analysis sections).  Everything a
record names is a light module (the scenario models, the node hooks); the analysis, figure and
command-line functions import their heavy modules (rosbags, matplotlib) when called.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

__all__ = ['Layer', 'CommandKind', 'Sweep', 'layers', 'hooks_for', 'command_kinds']


@dataclass(frozen=True)
class CommandKind:
    """A live-command kind: the role that applies it and the pydantic model of its ``spec``."""

    target: str
    model: type
    description: str


@dataclass(frozen=True)
class Sweep:
    """``spacecraft sweep NAME``: ``run(args) -> exit code`` prints a table, writes a figure."""

    run: Callable[[Any], int]
    description: str


@dataclass(frozen=True)
class Layer:
    """One layer's declaration (see the module docstring).

    Attributes
    ----------
    name : str
        The package name, the ``msg_schemas/<name>.yaml`` file and the analysis section key.
    sections : mapping
        Scenario section name -> ``(pydantic model or type, default)``, in document order.
    check : callable or None
        ``check(scenario)`` cross-section rules; raises a pydantic ValidationError located at
        the offending field.
    role_parameters : mapping
        Role -> ``builder(scenario) -> dict`` of ROS parameters (dotted names, SI); for a base
        role they are added to the node's own.
    hooks : mapping
        Base role -> ``factory(host) -> Hook`` (:mod:`spacecraft_nodes.graph.hooks`).
    command_kinds : mapping
        Kind -> :class:`CommandKind`.
    analysis : tuple
        ``(key, section(run) -> dict | None)`` pairs of ``spacecraft analyze``.
    text : callable or None
        ``text(doc) -> list[str]``: summary lines of the layer's sections.
    figures : callable or None
        ``figures(run, doc, out_dir) -> list[Path]``.
    sweeps : mapping
        Name -> :class:`Sweep`.
    register_cli : callable or None
        ``register_cli(subparsers)`` adds the layer's subcommands.
    """

    name: str
    sections: Mapping[str, tuple] = field(default_factory=dict)
    check: Callable | None = None
    role_parameters: Mapping[str, Callable] = field(default_factory=dict)
    hooks: Mapping[str, Callable] = field(default_factory=dict)
    command_kinds: Mapping[str, CommandKind] = field(default_factory=dict)
    analysis: tuple = ()
    text: Callable | None = None
    figures: Callable | None = None
    sweeps: Mapping[str, Sweep] = field(default_factory=dict)
    register_cli: Callable | None = None


@functools.cache
def layers() -> tuple[Layer, ...]:
    """Every layer, in order (imported on first use)."""
    from spacecraft_nodes.encoding.layer import LAYER as ENCODING
    from spacecraft_nodes.fault_diagnosis.layer import LAYER as FAULT_DIAGNOSIS
    from spacecraft_nodes.secure_estimation.layer import LAYER as SECURE_ESTIMATION

    return (SECURE_ESTIMATION, ENCODING, FAULT_DIAGNOSIS)


def hooks_for(role: str) -> list[Callable]:
    """The hook factories of ``role``, in layer order."""
    return [layer.hooks[role] for layer in layers() if role in layer.hooks]


def command_kinds() -> dict[str, CommandKind]:
    """Every layer's live-command kinds."""
    out: dict[str, CommandKind] = {}
    for layer in layers():
        out.update(layer.command_kinds)
    return out
