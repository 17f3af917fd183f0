"""Live injection commands: the typed envelope, its validation and the per-kind spec models.

Anyone may publish a command (``std_msgs/String`` holding one JSON object, schema in
``msg_schemas/commands.yaml``) on ``/sim/command``; ``spacecraft inject`` is the command-line
publisher.  The lockstep driver validates every command on receipt and answers on
``/sim/command_status`` — accepted (with the tick it takes effect) or rejected (with the reason).
An accepted command is relayed to its target node (``/plant/command`` or ``/network/command``) at
the next tick boundary, before that tick's ``/clock``, so it acts at a well-defined simulation
time and is recorded in the bag.  Scenario files can schedule the same commands
(``events: [{type: command, t_s: ..., command: {...}}]``).

Envelope::

    {"id": "c1", "kind": "sensor_attack", "action": "start", "name": "roll-bias",
     "spec": {"type": "bias", "sensor": 4, "bias_deg": 5.0}}

``kind`` selects the target node and the model that validates ``spec``; ``action`` is ``start``
(a new item called ``name``), ``change`` (replace the spec of a running item) or ``stop``
(end it; ``spec`` must be empty).  :data:`KINDS` holds the link's kind and every layer's
(``Layer.command_kinds`` in its ``layer.py``).
"""
from __future__ import annotations

import json
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError

from spacecraft_nodes.errors import CommandError
from spacecraft_nodes.layers import CommandKind, command_kinds
from spacecraft_nodes.scenario_base import Strict, one_line_error

__all__ = ['CommandError', 'Command', 'KINDS', 'parse_command', 'validate_spec', 'MAX_COMMAND_BYTES',
           'LinkChange']

MAX_COMMAND_BYTES = 16384




Name = Annotated[str, Field(min_length=1, max_length=64, pattern=r'^[A-Za-z0-9_.:\-]+$')]


class Command(Strict):
    id: Annotated[str, Field(max_length=64)] = ''
    kind: str
    action: Literal['start', 'change', 'stop']
    name: Name
    spec: dict = {}


class LinkChange(Strict):
    """Live change of the link (any subset of the fields; see core/link.py LinkParameters)."""

    direction: Literal['uplink', 'downlink', 'both'] = 'both'
    delay_ticks: Annotated[int, Field(ge=0, le=100000)] | None = None
    jitter_ticks: Annotated[int, Field(ge=0, le=100000)] | None = None
    drop_probability: Annotated[float, Field(ge=0.0, le=1.0)] | None = None
    p_good_to_bad: Annotated[float, Field(ge=0.0, le=1.0)] | None = None
    p_bad_to_good: Annotated[float, Field(ge=0.0, le=1.0)] | None = None
    loss_bad: Annotated[float, Field(ge=0.0, le=1.0)] | None = None
    duplicate_probability: Annotated[float, Field(ge=0.0, le=1.0)] | None = None

    def changes(self) -> dict:
        return {k: v for k, v in self.model_dump().items() if k != 'direction' and v is not None}


# kind -> what validates and applies it: the link's, then every layer's (``Layer.command_kinds``).
KINDS: dict[str, CommandKind] = {
    'link': CommandKind('network', LinkChange,
                        'change latency, jitter, loss, duplication of the link (action start/change; stop restores the scenario link)'),
    **command_kinds(),
}


def validate_spec(kind: str, spec: dict) -> Any:
    """Validate ``spec`` with the model of ``kind``; raise :class:`CommandError` with the reason."""
    if kind not in KINDS:
        raise CommandError(f'unknown kind {kind!r}; known: {", ".join(sorted(KINDS))}')
    try:
        return KINDS[kind].model.model_validate(spec)
    except ValidationError as exc:
        raise CommandError(one_line_error(exc, 'spec.')) from None
    except (TypeError, ValueError) as exc:  # model validators raising plain errors
        raise CommandError(f'spec: {exc}') from None


def parse_command(text: str | bytes) -> tuple[Command, Any]:
    """Parse and validate one command; return ``(envelope, validated spec or None for stop)``."""
    if isinstance(text, bytes):
        try:
            text = text.decode('utf-8')
        except UnicodeDecodeError:
            raise CommandError('not UTF-8 text') from None
    if not isinstance(text, str):
        raise CommandError(f'expected a JSON object as text, got {type(text).__name__}')
    if len(text.encode('utf-8', 'surrogatepass')) > MAX_COMMAND_BYTES:
        raise CommandError(f'command longer than {MAX_COMMAND_BYTES} bytes')
    try:
        raw = json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(CommandError(f'{c} is not allowed')))
    except CommandError:
        raise
    except (ValueError, RecursionError) as exc:
        raise CommandError(f'not valid JSON ({str(exc)[:80]})') from None
    if not isinstance(raw, dict):
        raise CommandError(f'expected a JSON object, got {type(raw).__name__}')
    try:
        cmd = Command.model_validate(raw)
    except ValidationError as exc:
        raise CommandError(one_line_error(exc)) from None
    if cmd.kind not in KINDS:
        raise CommandError(f'kind: unknown kind {cmd.kind!r}; known: {", ".join(sorted(KINDS))}')
    if cmd.action == 'stop':
        if cmd.spec:
            raise CommandError('spec: must be empty for action stop')
        return cmd, None
    return cmd, validate_spec(cmd.kind, cmd.spec)
