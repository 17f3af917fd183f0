"""`spacecraft report`: measure every entry of the reference table and write one report.

:func:`build_report` runs the measurements (:mod:`.measure`) and judges each against the source
report's value (:mod:`.reference`); :func:`write_report` writes ``report.md`` (one table per
report section: the report's value, the measured one, the verdict and why, the command; the
figures embedded from ``figures/``) and ``report.json`` (the same, machine-readable: the README
quotes its numbers from there).  The report campaign's graph runs (:mod:`.graph_runs`) add one
more table when asked for.
"""
from __future__ import annotations

import json
import math
import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from spacecraft_nodes.report.measure import Bench, Measured, measure
from spacecraft_nodes.report.reference import ReferenceItem, Verdict, judge, load_reference

__all__ = ['ReportRow', 'build_report', 'write_report', 'report_document', 'REPORT_NAME']

REPORT_NAME = 'report.md'


@dataclass(frozen=True)
class ReportRow:
    item: ReferenceItem
    measured: Measured
    verdict: Verdict
    seconds: float


def build_report(out_dir: str | Path, *, quick: bool = False,
                 items: Sequence[ReferenceItem] | None = None,
                 progress: Callable[[int, int, str], None] | None = None) -> list[ReportRow]:
    """Measure and judge every reference item; figures go into ``out_dir/figures``.

    A measurement that raises is recorded as ``not measured`` with its error, so one broken
    item does not lose the others.
    """
    items = load_reference() if items is None else items
    bench = Bench(Path(out_dir) / 'figures', quick=quick)
    rows = []
    for i, item in enumerate(items):
        t0 = time.perf_counter()
        try:
            m = measure(item.measure, bench)
        except Exception as exc:  # noqa: BLE001 - reported in the table, the others still run
            m = Measured(None, 'error', f'{type(exc).__name__}: {exc}'.split('\n')[0])
        rows.append(ReportRow(item, m, judge(item, m), time.perf_counter() - t0))
        if progress is not None:
            progress(i + 1, len(items), item.id)
    return rows


def command_of(row: ReportRow) -> str:
    """The command that reproduces a row: the measurement's own, else ``spacecraft report``."""
    return row.measured.command or f'spacecraft report  # measure.{row.item.measure}'


def _json_value(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (list, tuple)):
        return [_json_value(x) for x in v]
    if hasattr(v, 'item'):          # numpy scalar
        return _json_value(v.item())
    return v


def report_document(rows: Sequence[ReportRow], *, quick: bool, extra: dict | None = None) -> dict:
    """The report as JSON-ready data: protocol, one entry per item, verdict counts."""
    counts: dict[str, int] = {}
    for r in rows:
        counts[r.verdict.verdict] = counts.get(r.verdict.verdict, 0) + 1
    return {
        'protocol': 'quick' if quick else 'full',
        'machine': f'{platform.machine()}, {platform.python_implementation()} '
                   f'{platform.python_version()}',
        'verdicts': counts,
        'items': {r.item.id: {
            'where': r.item.where, 'quote': r.item.quote, 'reference': _json_value(r.item.value),
            'reference_shown': r.item.shown(), 'unit': r.item.unit,
            'measured': _json_value(r.measured.value), 'measured_shown': r.measured.shown,
            'detail': r.measured.detail, 'command': command_of(r),
            'figure': None if r.measured.figure is None else str(
                Path('figures') / Path(r.measured.figure).name),
            'verdict': r.verdict.verdict, 'why': r.verdict.why,
            'seconds': round(r.seconds, 2)} for r in rows},
        **(extra or {}),
    }


_MARK = {'match': '✅ match', 'differs': '⚠️ differs', 'not measured': '— not measured',
         'drawn': '🖼 drawn'}


def _cell(text: str) -> str:
    return str(text).replace('|', '\\|').replace('\n', ' ')


def _markdown(rows: Sequence[ReportRow], doc: dict, graph_section: list[str]) -> str:
    counts = ', '.join(f'{n} {k}' for k, n in doc['verdicts'].items())
    lines = [
        '# The source report, reproduced',
        '',
        'Every number, claim and figure of the source report (*Fault Diagnostics & Cyber-Security '
        'for a Spacecraft Attitude System*, `../shared/reference/`) beside the value this testbed '
        'measured, the verdict and the command that reproduces it. Written by `spacecraft report'
        + (' --quick' if doc['protocol'] == 'quick' else '') + '`; the reference values are the '
        'table `spacecraft_nodes/report/reference.yaml`, the measurements '
        '`spacecraft_nodes/report/measure.py`.',
        '',
        f"Protocol: **{doc['protocol']}**"
        + (' (short horizons, few seeds and swept values: coarser numbers, for the test)'
           if doc['protocol'] == 'quick' else '')
        + f". Machine: {doc['machine']}. Verdicts: {counts}.",
        '',
    ]
    section = None
    figures = []
    for r in rows:
        head = r.item.where.split(' / ')[0]
        if head != section:
            if figures:
                lines += figures
                figures = []
            section = head
            lines += ['', f'## {head}', '',
                      '| item | the report says | report | measured here | verdict | command |',
                      '|---|---|---|---|---|---|']
        where = r.item.where.split(' / ', 1)[-1]
        command = f'`{_cell(command_of(r))}`'
        lines.append(f'| `{r.item.id}` | {_cell(where)}: “{_cell(r.item.quote)}” | '
                     f'{_cell(r.item.shown())} | {_cell(r.measured.shown)} | '
                     f'{_MARK.get(r.verdict.verdict, r.verdict.verdict)} | {command} |')
        if r.measured.figure is not None:
            rel = Path('figures') / Path(r.measured.figure).name
            figures += ['', f'**{r.item.id}** — {r.item.quote}. {r.measured.detail}.', '',
                        f'![{r.item.id}]({rel.as_posix()})', '']
    lines += figures
    lines += ['', '## How each value was measured, and why a verdict is what it is', '']
    for r in rows:
        if r.item.check == 'figure':
            continue
        lines.append(f'* `{r.item.id}` ({_MARK.get(r.verdict.verdict, r.verdict.verdict)}): '
                     f'{r.measured.detail}. Verdict: {r.verdict.why}.')
    lines += graph_section
    return '\n'.join(lines) + '\n'


def write_report(rows: Sequence[ReportRow], out_dir: str | Path, *, quick: bool,
                 graph: dict | None = None) -> Path:
    """Write ``report.md`` and ``report.json`` into ``out_dir``; return the Markdown's path."""
    from spacecraft_nodes.report.graph_runs import graph_markdown

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc = report_document(rows, quick=quick, extra={'graph_runs': graph} if graph else None)
    (out / 'report.json').write_text(json.dumps(doc, indent=2, allow_nan=False))
    path = out / REPORT_NAME
    path.write_text(_markdown(rows, doc, graph_markdown(graph)))
    return path
