"""Which publishers belong to this run: a per-run secret and a roster of proven participants.

The lockstep (acks, ``/clock``), the driver's relayed commands and every recorded topic must
come from the run's own processes, never from a stranger that joined the ROS domain.  ROS 2 hands
every received message's *publisher GID* to the subscription (``message_info``); in DDS the GID
is the writer's RTPS GUID, whose first 12 octets, the *GUID prefix*, name the participant (the
process's ROS context) that owns the writer.  So a receiver that knows the prefixes of the run's
participants can drop everything else.  Each participant proves it belongs to the run like this:

1. the orchestrator creates a random 256-bit *run secret* for the run and hands it to its
   processes in a file readable by its owner only (mode 0600), named by the environment variable
   :data:`RUN_SECRET_ENV`; it never comes from the scenario's seed;
2. every node publishes on ``/sim/roster`` a *hello* ``{roles, nonce}`` with a fresh random nonce
   and ``tag = HMAC-SHA256(secret, "hello" | body)``, and receives it itself: the GID of its own
   hello tells it its own GUID prefix ``P``;
3. it then publishes an *identity* ``{roles, prefix: P}`` tagged the same way.  A receiver trusts
   prefix ``P`` for those roles iff the tag verifies and the identity arrived from a writer whose
   GID starts with ``P``.  A stranger cannot make a tag without the secret, and replaying a
   captured identity from its own participant fails the prefix check.

A message is then admitted on a topic iff its publisher's prefix is trusted for one of the roles
that the topic contract lets publish it (:meth:`Roster.admits`), e.g. ``/plant/command`` only from
the participant that proved the role ``sim_driver``.

Limits: this stops any participant that does not hold the run secret, including one written with
rclpy and the project's own code.  An attacker who forges DDS GUID prefixes below the ROS layer, or
who can read the owner's files (the same user, root), is left to the private network namespace
(see the run's isolation) and the detectors.

No rclpy here; the lockstep plumbing feeds :class:`Roster` the messages and their GIDs.
"""
from __future__ import annotations

import hashlib
import hmac
import json
import os
import secrets
import stat
from dataclasses import dataclass
from pathlib import Path

__all__ = ['RUN_SECRET_ENV', 'SECRET_OCTETS', 'PREFIX_OCTETS', 'MAX_ANNOUNCEMENT_OCTETS', 'TrustError',
           'create_secret_file', 'load_secret_file', 'secret_from_environment', 'sign', 'verify',
           'gid_prefix', 'Announcement', 'hello', 'identity', 'parse_announcement', 'Roster']

RUN_SECRET_ENV = 'SPACECRAFT_RUN_SECRET_FILE'
SECRET_OCTETS = 32
PREFIX_OCTETS = 12          # RTPS GUID prefix
NONCE_OCTETS = 16
MAX_ANNOUNCEMENT_OCTETS = 4096
_ROLE_CHARS = set('abcdefghijklmnopqrstuvwxyz0123456789_')


class TrustError(ValueError):
    """A run secret, tag or announcement that cannot be used; one line saying why."""


# -- the run secret ----------------------------------------------------------------------------

def create_secret_file(path) -> bytes:
    """Write a fresh random run secret to ``path`` (created, mode 0600) and return it."""
    path = Path(path)
    secret = secrets.token_bytes(SECRET_OCTETS)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except OSError as exc:
        raise TrustError(f'cannot create run secret file {path}: {exc.strerror}') from None
    with os.fdopen(fd, 'w') as fh:
        os.fchmod(fh.fileno(), 0o600)
        fh.write(secret.hex() + '\n')
    return secret


def load_secret_file(path) -> bytes:
    """Read a run secret (64 hex digits) from a regular file that only its owner can access."""
    path = Path(path)
    try:
        st = os.stat(path)
        if not stat.S_ISREG(st.st_mode):
            raise TrustError(f'run secret file {path} is not a regular file')
        if st.st_mode & 0o077:
            raise TrustError(f'run secret file {path} is accessible by group or others '
                             f'(mode {stat.S_IMODE(st.st_mode):04o})')
        text = path.read_text(encoding='ascii').strip()
    except TrustError:
        raise
    except FileNotFoundError:
        raise TrustError(f'run secret file {path} does not exist') from None
    except (OSError, UnicodeDecodeError) as exc:
        raise TrustError(f'cannot read run secret file {path}: {getattr(exc, "strerror", None) or exc}') from None
    try:
        secret = bytes.fromhex(text)
    except ValueError:
        secret = b''
    if len(secret) != SECRET_OCTETS:
        raise TrustError(f'run secret file {path} must hold {2 * SECRET_OCTETS} hex digits')
    return secret


def secret_from_environment(environ=None) -> bytes | None:
    """The run secret named by :data:`RUN_SECRET_ENV`, or None when the variable is unset (a node
    started by hand, outside the orchestrator, then trusts every publisher as before)."""
    environ = os.environ if environ is None else environ
    path = environ.get(RUN_SECRET_ENV)
    return load_secret_file(path) if path else None


# -- tags --------------------------------------------------------------------------------------

def sign(secret: bytes, context: str, body: bytes) -> str:
    """``HMAC-SHA256(secret, context | 0x00 | body)`` as hex (RFC 2104); the context keeps a tag
    made for one purpose from being accepted for another."""
    return hmac.new(secret, context.encode() + b'\x00' + body, hashlib.sha256).hexdigest()


def verify(secret: bytes, context: str, body: bytes, tag) -> bool:
    """Constant-time check of :func:`sign`'s tag; False for anything that is not a hex string."""
    if not isinstance(tag, str) or len(tag) != 64:
        return False
    return hmac.compare_digest(sign(secret, context, body), tag)


def gid_prefix(gid) -> bytes | None:
    """The participant part (GUID prefix, first 12 octets) of a publisher GID as rclpy reports it
    in ``message_info['publisher_gid']`` (``{'implementation_identifier', 'data'}``) or as octets;
    None if there is none."""
    if isinstance(gid, dict):
        gid = gid.get('data')
    if isinstance(gid, (bytes, bytearray, list, tuple)):
        try:
            octets = bytes(gid)
        except (TypeError, ValueError):
            return None
        return octets[:PREFIX_OCTETS] if len(octets) >= PREFIX_OCTETS else None
    return None


# -- announcements -----------------------------------------------------------------------------

@dataclass(frozen=True)
class Announcement:
    """A verified hello (``prefix is None``, carries a nonce) or identity (carries the prefix)."""

    roles: tuple[str, ...]
    nonce: str | None = None
    prefix: bytes | None = None


def _body(kind: str, fields: dict) -> bytes:
    return json.dumps({'kind': kind, **fields}, sort_keys=True, separators=(',', ':')).encode()


def _check_roles(roles) -> tuple[str, ...]:
    if not isinstance(roles, (list, tuple)) or not roles or len(roles) > 32 \
            or not all(isinstance(r, str) and 0 < len(r) <= 64 and set(r) <= _ROLE_CHARS for r in roles):
        raise TrustError('roles must be a non-empty list of role names')
    return tuple(roles)


def _announce(secret: bytes, kind: str, fields: dict) -> str:
    body = _body(kind, fields)
    return json.dumps({'kind': kind, **fields, 'tag': sign(secret, 'roster', body)}, separators=(',', ':'))


def hello(secret: bytes, roles, nonce: str | None = None) -> tuple[str, str]:
    """A tagged hello and its nonce (fresh random unless given)."""
    nonce = nonce or secrets.token_hex(NONCE_OCTETS)
    return _announce(secret, 'hello', {'roles': list(_check_roles(roles)), 'nonce': nonce}), nonce


def identity(secret: bytes, roles, prefix: bytes) -> str:
    """A tagged identity: these roles run in the participant whose GUID prefix is ``prefix``."""
    if not isinstance(prefix, bytes) or len(prefix) != PREFIX_OCTETS:
        raise TrustError(f'a GUID prefix is {PREFIX_OCTETS} octets')
    return _announce(secret, 'identity', {'roles': list(_check_roles(roles)), 'prefix': prefix.hex()})


def parse_announcement(secret: bytes, text) -> Announcement:
    """Verify a ``/sim/roster`` message; raises :class:`TrustError` (reason) for anything else."""
    if not isinstance(text, str) or len(text) > MAX_ANNOUNCEMENT_OCTETS:
        raise TrustError('oversized or non-text announcement')
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError):
        raise TrustError('announcement is not JSON') from None
    if not isinstance(doc, dict):
        raise TrustError('announcement is not a JSON object')
    kind, tag = doc.pop('kind', None), doc.pop('tag', None)
    expected = {'hello': {'roles', 'nonce'}, 'identity': {'roles', 'prefix'}}.get(kind)
    if expected is None or set(doc) != expected:
        raise TrustError('announcement has unknown kind or fields')
    roles = _check_roles(doc['roles'])
    if not verify(secret, 'roster', _body(kind, doc), tag):
        raise TrustError('announcement tag does not verify (not signed with this run\'s secret)')
    if kind == 'hello':
        if not isinstance(doc['nonce'], str) or len(doc['nonce']) > 64:
            raise TrustError('bad hello nonce')
        return Announcement(roles, nonce=doc['nonce'])
    try:
        prefix = bytes.fromhex(doc['prefix']) if isinstance(doc['prefix'], str) else b''
    except ValueError:
        prefix = b''
    if len(prefix) != PREFIX_OCTETS:
        raise TrustError('bad identity prefix')
    return Announcement(roles, prefix=prefix)


class Roster:
    """One node's view of the run's participants (see the module docstring).

    Parameters
    ----------
    secret : bytes or None
        The run secret; None disables the checks (every publisher is admitted).
    roles : sequence of str
        The roles of the node that keeps this roster (announced in its hello and identity).
    """

    def __init__(self, secret: bytes | None, roles):
        self.secret = secret
        self.roles = _check_roles(list(roles))
        self.trusted: dict[bytes, set[str]] = {}     # prefix -> roles proven from it
        self.own_prefix: bytes | None = None
        self.rejected = 0
        self._nonce = None

    @property
    def enabled(self) -> bool:
        return self.secret is not None

    def hello(self) -> str:
        """The hello to publish (the same nonce until the node has learnt its own prefix)."""
        text, self._nonce = hello(self.secret, self.roles, self._nonce)
        return text

    def identity(self) -> str:
        return identity(self.secret, self.roles, self.own_prefix)

    def on_announcement(self, text, publisher_gid) -> str | None:
        """Take one ``/sim/roster`` message.  Returns ``'learnt own prefix'`` when this node's own
        hello came back (it should publish its identity now), ``'trusted'`` for a new verified
        identity, None if nothing changed; a rejection is counted and raises :class:`TrustError`."""
        if not self.enabled:
            return None
        prefix = gid_prefix(publisher_gid)
        try:
            ann = parse_announcement(self.secret, text)
            if prefix is None:
                raise TrustError('announcement without a publisher GID')
            if ann.prefix is None:   # hello: only our own tells us anything (our prefix)
                if ann.nonce == self._nonce and self.own_prefix is None:
                    self.own_prefix = prefix
                    self._trust(prefix, ann.roles)
                    return 'learnt own prefix'
                return None
            if ann.prefix != prefix:
                raise TrustError('identity replayed from another participant (GUID prefix differs)')
        except TrustError:
            self.rejected += 1
            raise
        return 'trusted' if self._trust(prefix, ann.roles) else None

    def _trust(self, prefix: bytes, roles) -> bool:
        known = self.trusted.setdefault(prefix, set())
        new = not set(roles) <= known
        known.update(roles)
        return new

    def trusted_roles(self) -> set[str]:
        return set().union(*self.trusted.values()) if self.trusted else set()

    def missing(self, roles) -> list[str]:
        """Which of ``roles`` no participant has proven yet (empty when checks are disabled)."""
        return [] if not self.enabled else sorted(set(roles) - self.trusted_roles())

    def admits(self, publisher_gid, publisher_roles) -> bool:
        """Is a message from this publisher acceptable on a topic that ``publisher_roles`` publish?"""
        if not self.enabled:
            return True
        roles = self.trusted.get(gid_prefix(publisher_gid))
        return roles is not None and not roles.isdisjoint(publisher_roles)
