"""The source report's numbers and figures (``reference.yaml``) and the verdict on each.

:func:`load_reference` reads the table (one line naming the entry and field on a bad one);
:func:`judge` compares a :class:`~spacecraft_nodes.report.measure.Measured` value with its entry
by the entry's ``check`` and returns a :class:`Verdict` -- ``match``, ``differs`` (with why),
``not measured`` or ``drawn`` (figures).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from spacecraft_nodes.yamlio import load_yaml

from spacecraft_nodes.errors import SpacecraftNodesError

__all__ = ['ReferenceTableError', 'ReferenceItem', 'Verdict', 'CHECKS', 'load_reference', 'judge']

CHECKS = ('close', 'at_most', 'at_least', 'equal', 'claim', 'figure')


class ReferenceTableError(SpacecraftNodesError):
    """A malformed reference table (the message names the entry and field)."""


@dataclass(frozen=True)
class ReferenceItem:
    """One number, claim or figure of the source report (fields as in ``reference.yaml``)."""

    id: str
    where: str
    quote: str
    check: str
    measure: str
    value: Any = None
    unit: str = ''
    tolerance: float | None = None
    why_if_differs: str = ''

    def shown(self) -> str:
        """The reference value as the report states it."""
        if self.check == 'figure':
            return 'figure'
        if self.check == 'claim':
            return 'claimed'
        v = self.value
        if isinstance(v, list):
            text = ', '.join('{' + ','.join(map(str, s)) + '}' if isinstance(s, list) else str(s)
                             for s in v)
        else:
            text = f'{v:g}' if isinstance(v, float) else str(v)
        prefix = {'close': '≈ ', 'at_most': '≤ ', 'at_least': '≥ '}.get(self.check, '')
        tol = f' ± {self.tolerance:g}' if self.check == 'close' and self.tolerance else ''
        return f'{prefix}{text}{tol}' + (f' {self.unit}' if self.unit else '')


@dataclass(frozen=True)
class Verdict:
    """``verdict`` is ``match``, ``differs``, ``not measured`` or ``drawn``; ``why`` says why."""

    verdict: str
    why: str


_FIELDS = {f for f in ReferenceItem.__dataclass_fields__}


def _item(raw: Any, index: int, source: str) -> ReferenceItem:
    where = f'{source}: items.{index}'
    if not isinstance(raw, dict):
        raise ReferenceTableError(f'{where}: expected a mapping, got {type(raw).__name__}')
    unknown = set(raw) - _FIELDS
    if unknown:
        raise ReferenceTableError(f'{where}: unknown field(s) {", ".join(sorted(unknown))}')
    for key in ('id', 'where', 'quote', 'check', 'measure'):
        if not isinstance(raw.get(key), str) or not raw[key]:
            raise ReferenceTableError(f'{where}.{key}: required text field missing')
    item = ReferenceItem(**raw)
    if item.check not in CHECKS:
        raise ReferenceTableError(f'{where}.check: {item.check!r} is not one of {", ".join(CHECKS)}')
    if item.check in ('close', 'at_most', 'at_least') and not isinstance(item.value, (int, float)):
        raise ReferenceTableError(f'{where}.value: check {item.check!r} needs a number')
    if item.check == 'close' and not (isinstance(item.tolerance, (int, float))
                                      and item.tolerance >= 0):
        raise ReferenceTableError(f'{where}.tolerance: check close needs a tolerance >= 0')
    return item


def load_reference(path: str | Path | None = None) -> tuple[ReferenceItem, ...]:
    """The reference table (default: the shipped ``reference.yaml``), in report order."""
    if path is None:
        text = resources.files('spacecraft_nodes.report').joinpath('reference.yaml').read_text()
        source = 'reference.yaml'
    else:
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise ReferenceTableError(f'{path}: cannot read the reference table ({exc.strerror})') \
                from None
        source = path.name
    try:
        doc = load_yaml(text)
    except yaml.YAMLError as exc:
        raise ReferenceTableError(f'{source}: not valid YAML ({exc})'.split('\n')[0]) from None
    if not isinstance(doc, dict) or not isinstance(doc.get('items'), list):
        raise ReferenceTableError(f'{source}: expected a mapping with a list under items')
    items = tuple(_item(raw, i, source) for i, raw in enumerate(doc['items']))
    ids = [i.id for i in items]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise ReferenceTableError(f'{source}: duplicate id(s) {", ".join(dup)}')
    return items


def _normal(v):
    if isinstance(v, (list, tuple)):
        return [_normal(x) for x in v]
    return v


def judge(item: ReferenceItem, measured) -> Verdict:
    """Compare ``measured.value`` with ``item`` by ``item.check``."""
    v = measured.value
    if item.check == 'figure':
        return Verdict('drawn', 'redrawn by this testbed' if measured.figure else 'not drawn')
    if v is None:
        return Verdict('not measured', measured.detail)
    if item.check == 'claim':
        ok = bool(v) is bool(item.value)
        reason = 'the claim holds here' if ok else 'the claim does not hold here'
    elif item.check == 'equal':
        ok = _normal(v) == _normal(item.value)
        reason = 'equal' if ok else f'{v!r} is not {item.value!r}'
    else:
        x, ref = float(v), float(item.value)
        if not math.isfinite(x):
            return Verdict('differs', f'measured {x} (not finite)' +
                           (f'; {item.why_if_differs}' if item.why_if_differs else ''))
        if item.check == 'close':
            ok = abs(x - ref) <= item.tolerance
            reason = (f'within ±{item.tolerance:g} of {ref:g}' if ok else
                      f'{x:.4g} lies {abs(x - ref):.3g} from {ref:g}, beyond ±{item.tolerance:g}')
        elif item.check == 'at_most':
            ok = x <= ref
            reason = f'{x:.4g} ≤ {ref:g}' if ok else f'{x:.4g} > {ref:g}'
        else:
            ok = x >= ref
            reason = f'{x:.4g} ≥ {ref:g}' if ok else f'{x:.4g} < {ref:g}'
    if ok:
        return Verdict('match', reason)
    return Verdict('differs', reason + (f'. Why: {item.why_if_differs}' if item.why_if_differs
                                        else ''))
