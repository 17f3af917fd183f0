"""An authenticated radio link in the manner of CCSDS SDLS: frames, security associations, anti-replay.

A frame carries one payload (a sensor sample or a torque command) across one direction of the
link, laid out as the Space Data Link Security protocol lays out a protected transfer frame
(CCSDS 355.0-B):

``| primary header (h octets) | SPI (2) | IV (12) | data field (ciphertext) | MAC (16) |``

* **primary header**: what the link itself must read, in the clear (here the sample time, by which
  the network slots the frame), fixed in length per link; authenticated, not encrypted.
* **security header** = SPI + IV.  The Security Parameter Index names the security association
  (SA) that protects the frame; the initialisation vector carries the frame's **sequence number**
  ``n`` (96 bits, big-endian), so every frame of an SA has a distinct GCM nonce.
* **data field** = the payload encrypted with AES-256-GCM under the SA's key;
  **MAC trailer** = the 128-bit GCM tag over the data field with the primary and security headers
  as additional authenticated data, so no header octet can be changed either.

One SA, with its own key, per link direction.  The receiver of an SA keeps the last sequence
number it accepted, ``n_last``, and the **anti-replay rule** of SDLS as CryptoLib implements it:
a frame is accepted iff its MAC verifies *and* ``n_last < n <= n_last + W`` (window ``W``); only
then does ``n_last`` advance to ``n``.  An exact replay, a reordered older frame and a duplicate
are therefore refused, as is an authentic frame from too far ahead; a forged or tampered frame
never moves ``n_last``.  The MAC is checked before the window so that a rejection's reason tells
a forgery (``bad_mac``) from an authentic frame seen again (``replayed``).

Keys.  A run uses a *key file* (JSON, mode 0600) that holds one 256-bit master key and SPI per
direction: the run creates it from the operating system's random source
(:func:`create_key_file`) or the user supplies one (:func:`load_key_file`); keys never come from
the scenario's seed.  Each run derives its session keys from the master keys and a fresh random
*run nonce* with HKDF-SHA256 (RFC 5869, :func:`session_association`), so a key file used for many
runs never repeats a (key, IV) pair, although every run's sequence numbers start again at 1.

No rclpy here: the nodes translate messages to payload octets and call :class:`FrameSender` and
:class:`FrameReceiver`.
"""
from __future__ import annotations

import json
import os
import secrets
import stat
from dataclasses import dataclass, field
from pathlib import Path

from cryptography.exceptions import InvalidTag
from cryptography.hazmat.primitives import hashes
from cryptography.hazmat.primitives.ciphers.aead import AESGCM
from cryptography.hazmat.primitives.kdf.hkdf import HKDF

__all__ = [
    'SPI_OCTETS', 'IV_OCTETS', 'MAC_OCTETS', 'HEADER_OCTETS', 'OVERHEAD_OCTETS', 'KEY_OCTETS',
    'RUN_NONCE_OCTETS', 'DEFAULT_REPLAY_WINDOW', 'DEFAULT_MAX_PAYLOAD_OCTETS', 'DIRECTIONS',
    'DEFAULT_SPI', 'REJECTION_REASONS', 'SdlsError', 'KeyFileError',
    'SecurityAssociation', 'SecurityHeader', 'FrameSender', 'FrameReceiver', 'OpenResult',
    'SecurityCounters', 'KeyFile', 'aead_seal', 'aead_open', 'parse_header', 'new_run_nonce',
    'session_association', 'create_key_file', 'load_key_file',
]

SPI_OCTETS = 2
IV_OCTETS = 12
MAC_OCTETS = 16
HEADER_OCTETS = SPI_OCTETS + IV_OCTETS
OVERHEAD_OCTETS = HEADER_OCTETS + MAC_OCTETS
KEY_OCTETS = 32            # AES-256
RUN_NONCE_OCTETS = 16
MAX_SEQUENCE_NUMBER = 2 ** (8 * IV_OCTETS) - 1
DEFAULT_REPLAY_WINDOW = 65536
DEFAULT_MAX_PAYLOAD_OCTETS = 4096

#: The link's two directions, as this project names them (``link.uplink``, ``link.downlink``):
#: the uplink carries sensor frames from the plant to the controller, the downlink torque
#: frames from the controller to the plant.
DIRECTIONS = ('uplink', 'downlink')
DEFAULT_SPI = {'uplink': 1, 'downlink': 2}

#: Why the receiver refused a frame (the counters of :class:`SecurityCounters`).
REJECTION_REASONS = ('malformed', 'unknown_spi', 'bad_mac', 'replayed', 'out_of_window')

KEY_FILE_FORMAT = 'spacecraft_nodes/sdls-keys/1'
_HKDF_INFO = b'spacecraft_nodes sdls session key '


class SdlsError(ValueError):
    """A security association or frame parameter that cannot be used."""


class KeyFileError(SdlsError):
    """A key file that cannot be created, read or used; the message is one line naming the file."""


def _check_spi(spi) -> int:
    if isinstance(spi, bool) or not isinstance(spi, int) or not 1 <= spi <= 0xFFFE:
        raise SdlsError(f'SPI must be an integer in 1..65534, got {spi!r}')
    return spi


def _check_key(key) -> bytes:
    if not isinstance(key, (bytes, bytearray)) or len(key) != KEY_OCTETS:
        got = f'{len(key)} octets' if isinstance(key, (bytes, bytearray)) else repr(type(key).__name__)
        raise SdlsError(f'an AES-256 key is {KEY_OCTETS} octets, got {got}')
    return bytes(key)


# -- the AEAD primitive ------------------------------------------------------------------------

def aead_seal(key: bytes, iv: bytes, plaintext: bytes, aad: bytes = b'') -> tuple[bytes, bytes]:
    """AES-GCM encryption (NIST SP 800-38D): ``(C, T) = GCM-AE_K(IV, P, A)`` with a 128-bit tag.

    The one place where a frame is encrypted; checked against published vectors.

    Returns
    -------
    ciphertext, tag : bytes
        ``len(ciphertext) == len(plaintext)``, ``len(tag) == 16``.
    """
    out = AESGCM(key).encrypt(iv, plaintext, aad or None)
    return out[:-MAC_OCTETS], out[-MAC_OCTETS:]


def aead_open(key: bytes, iv: bytes, ciphertext: bytes, tag: bytes, aad: bytes = b'') -> bytes | None:
    """AES-GCM authenticated decryption ``GCM-AD_K(IV, C, A, T)``: the plaintext, or None if the
    tag does not verify (nothing of an unauthentic frame is ever returned)."""
    try:
        return AESGCM(key).decrypt(iv, ciphertext + tag, aad or None)
    except InvalidTag:
        return None


# -- frames ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SecurityAssociation:
    """One direction's security association: SPI and AES-256 key.

    Parameters
    ----------
    spi : int
        Security Parameter Index, 1..65534 (0 and 65535 are reserved).
    key : bytes
        32-octet AES-256 key.  Never printed (``repr`` hides it).
    """

    spi: int
    key: bytes = field(repr=False)

    def __post_init__(self):
        _check_spi(self.spi)
        object.__setattr__(self, 'key', _check_key(self.key))
        object.__setattr__(self, '_aead', AESGCM(self.key))

    def seal(self, sequence_number: int, payload: bytes, primary_header: bytes = b'') -> bytes:
        """The frame ``primary header | SPI | IV(n) | C | T`` of ``payload`` under sequence number
        ``n``; the AAD is everything before the data field."""
        aad = bytes(primary_header) + SecurityHeader(self.spi, sequence_number).to_bytes()
        return aad + self._aead.encrypt(aad[-IV_OCTETS:], bytes(payload), aad)

    def verify(self, frame: bytes, primary_octets: int = 0) -> bytes | None:
        """The payload of a well-formed frame of this SA if its MAC verifies, else None."""
        split = primary_octets + HEADER_OCTETS
        aad, body = frame[:split], frame[split:]
        try:
            return self._aead.decrypt(aad[-IV_OCTETS:], body, aad)
        except InvalidTag:
            return None


@dataclass(frozen=True)
class SecurityHeader:
    """SPI and sequence number; the IV is the sequence number as 12 big-endian octets."""

    spi: int
    sequence_number: int

    def __post_init__(self):
        n = self.sequence_number
        if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= MAX_SEQUENCE_NUMBER:
            raise SdlsError(f'sequence number must be an integer in 0..2**96-1, got {n!r}')

    @property
    def iv(self) -> bytes:
        return self.sequence_number.to_bytes(IV_OCTETS, 'big')

    def to_bytes(self) -> bytes:
        return self.spi.to_bytes(SPI_OCTETS, 'big') + self.iv


def parse_header(frame: bytes, primary_octets: int = 0) -> SecurityHeader:
    """The security header after the primary header (raises :class:`SdlsError` if too short)."""
    h = primary_octets
    if len(frame) < h + HEADER_OCTETS:
        raise SdlsError(f'a frame has at least {h + HEADER_OCTETS} header octets, got {len(frame)}')
    return SecurityHeader(int.from_bytes(frame[h:h + SPI_OCTETS], 'big'),
                          int.from_bytes(frame[h + SPI_OCTETS:h + HEADER_OCTETS], 'big'))


class FrameSender:
    """The sending end of one SA: seals payloads with sequence numbers 1, 2, 3, ...

    A sender never reuses a sequence number, hence never a GCM nonce under its key.
    """

    def __init__(self, sa: SecurityAssociation):
        self.sa = sa
        self.last_sequence_number = 0

    def seal(self, payload: bytes, primary_header: bytes = b'') -> bytes:
        n = self.last_sequence_number + 1
        frame = self.sa.seal(n, payload, primary_header)
        self.last_sequence_number = n
        return frame


@dataclass
class SecurityCounters:
    """Frames accepted and refused, by reason, since the receiver started (cumulative)."""

    accepted: int = 0
    malformed: int = 0
    unknown_spi: int = 0
    bad_mac: int = 0
    replayed: int = 0
    out_of_window: int = 0

    @property
    def rejected(self) -> int:
        return sum(getattr(self, r) for r in REJECTION_REASONS)

    def as_dict(self) -> dict[str, int]:
        return {'accepted': self.accepted, **{r: getattr(self, r) for r in REJECTION_REASONS}}


@dataclass(frozen=True)
class OpenResult:
    """What the receiver made of one frame: the payload if accepted, else the reason."""

    reason: str                       # 'accepted' or one of REJECTION_REASONS
    payload: bytes | None = None
    sequence_number: int | None = None
    primary_header: bytes | None = None   # authenticated, if accepted

    @property
    def accepted(self) -> bool:
        return self.reason == 'accepted'


class FrameReceiver:
    """The receiving end of one SA, with the anti-replay window (module docstring).

    Parameters
    ----------
    sa : SecurityAssociation
    window : int
        ``W``: the largest jump of sequence number accepted, ``n_last < n <= n_last + W``.  It is
        also the longest run of consecutive lost frames the link survives: after more than ``W``
        lost frames every later authentic frame is out of the window (SDLS then needs a re-keying
        procedure), so the default is generous.
    max_payload_octets : int
        Longer frames are refused as malformed before any cryptography is spent on them.
    primary_header_octets : int
        Length of the link's primary header (the same for every frame of the link).
    """

    def __init__(self, sa: SecurityAssociation, window: int = DEFAULT_REPLAY_WINDOW,
                 max_payload_octets: int = DEFAULT_MAX_PAYLOAD_OCTETS, primary_header_octets: int = 0):
        if isinstance(window, bool) or not isinstance(window, int) or window < 1:
            raise SdlsError(f'replay window must be an integer >= 1, got {window!r}')
        if isinstance(max_payload_octets, bool) or not isinstance(max_payload_octets, int) \
                or max_payload_octets < 0:
            raise SdlsError(f'max_payload_octets must be an integer >= 0, got {max_payload_octets!r}')
        if isinstance(primary_header_octets, bool) or not isinstance(primary_header_octets, int) \
                or primary_header_octets < 0:
            raise SdlsError(f'primary_header_octets must be an integer >= 0, got {primary_header_octets!r}')
        self.sa = sa
        self.window = window
        self.primary_octets = primary_header_octets
        self.min_frame_octets = primary_header_octets + OVERHEAD_OCTETS
        self.max_frame_octets = self.min_frame_octets + max_payload_octets
        self.last_sequence_number = 0
        self.counters = SecurityCounters()

    def open(self, frame) -> OpenResult:
        """Check one frame; never raises on hostile input (any object, any length)."""
        result = self._check(frame)
        if result.accepted:
            self.last_sequence_number = result.sequence_number
            self.counters.accepted += 1
        else:
            setattr(self.counters, result.reason, getattr(self.counters, result.reason) + 1)
        return result

    def _check(self, frame) -> OpenResult:
        if isinstance(frame, (bytearray, memoryview)):
            frame = bytes(frame)
        if not isinstance(frame, bytes) or not self.min_frame_octets <= len(frame) <= self.max_frame_octets:
            return OpenResult('malformed')
        header = parse_header(frame, self.primary_octets)
        if header.spi != self.sa.spi:
            return OpenResult('unknown_spi', sequence_number=header.sequence_number)
        payload = self.sa.verify(frame, self.primary_octets)
        n = header.sequence_number
        if payload is None:
            return OpenResult('bad_mac', sequence_number=n)
        if n <= self.last_sequence_number:
            return OpenResult('replayed', sequence_number=n)
        if n > self.last_sequence_number + self.window:
            return OpenResult('out_of_window', sequence_number=n)
        return OpenResult('accepted', payload, n, frame[:self.primary_octets])


# -- keys --------------------------------------------------------------------------------------

def new_run_nonce() -> bytes:
    """A fresh random run nonce (operating-system randomness, never the scenario's seed)."""
    return secrets.token_bytes(RUN_NONCE_OCTETS)


def session_association(master: SecurityAssociation, run_nonce: bytes, direction: str) -> SecurityAssociation:
    """The run's SA of one direction: same SPI, key ``HKDF-SHA256(master.key, salt=run_nonce,
    info=... direction SPI)`` (RFC 5869), so each run has fresh keys under one key file."""
    if direction not in DIRECTIONS:
        raise SdlsError(f'direction must be one of {list(DIRECTIONS)}, got {direction!r}')
    if not isinstance(run_nonce, bytes) or len(run_nonce) != RUN_NONCE_OCTETS:
        raise SdlsError(f'a run nonce is {RUN_NONCE_OCTETS} octets, got {run_nonce!r}')
    info = _HKDF_INFO + direction.encode() + master.spi.to_bytes(SPI_OCTETS, 'big')
    key = HKDF(algorithm=hashes.SHA256(), length=KEY_OCTETS, salt=run_nonce, info=info).derive(master.key)
    return SecurityAssociation(master.spi, key)


@dataclass(frozen=True)
class KeyFile:
    """The master SA of each direction, as read from or written to a key file."""

    path: Path
    associations: dict  # direction -> SecurityAssociation

    def association(self, direction: str) -> SecurityAssociation:
        return self.associations[direction]

    def session(self, direction: str, run_nonce: bytes) -> SecurityAssociation:
        return session_association(self.associations[direction], run_nonce, direction)


def create_key_file(path, spis: dict | None = None) -> KeyFile:
    """Write a new key file with fresh random keys, readable by its owner only (mode 0600).

    Refuses to overwrite an existing file.  ``spis`` overrides :data:`DEFAULT_SPI`.
    """
    path = Path(path)
    spis = {**DEFAULT_SPI, **(spis or {})}
    assoc = {d: SecurityAssociation(spis[d], secrets.token_bytes(KEY_OCTETS)) for d in DIRECTIONS}
    if len({sa.spi for sa in assoc.values()}) != len(assoc):
        raise KeyFileError(f'{path}: the two directions need different SPIs, got {spis}')
    doc = {'format': KEY_FILE_FORMAT,
           'associations': {d: {'spi': sa.spi, 'key': sa.key.hex()} for d, sa in assoc.items()}}
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        raise KeyFileError(f'key file {path} already exists; remove it or pass it as the key file to use') from None
    except OSError as exc:
        raise KeyFileError(f'cannot create key file {path}: {exc.strerror}') from None
    with os.fdopen(fd, 'w') as fh:
        os.fchmod(fh.fileno(), 0o600)  # whatever the umask
        json.dump(doc, fh, indent=1)
        fh.write('\n')
    return KeyFile(path, assoc)


def load_key_file(path) -> KeyFile:
    """Read a key file; every defect is a :class:`KeyFileError` with one line naming the file.

    The file must be a regular file that neither group nor others can read or write (as ssh
    demands of private keys), JSON of the format :func:`create_key_file` writes, with a
    64-hex-digit key and a distinct SPI for each of :data:`DIRECTIONS`.
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise KeyFileError(f'key file {path} does not exist') from None
    except OSError as exc:
        raise KeyFileError(f'cannot read key file {path}: {exc.strerror}') from None
    if not stat.S_ISREG(st.st_mode):
        raise KeyFileError(f'key file {path} is not a regular file')
    if st.st_mode & 0o077:
        raise KeyFileError(f'key file {path} is accessible by group or others '
                           f'(mode {stat.S_IMODE(st.st_mode):04o}); run chmod 600 {path}')
    try:
        text = path.read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError) as exc:
        raise KeyFileError(f'cannot read key file {path}: {getattr(exc, "strerror", None) or exc}') from None
    try:
        doc = json.loads(text)
    except ValueError as exc:
        raise KeyFileError(f'key file {path} is not valid JSON ({exc.msg}, line {exc.lineno})') from None
    if not isinstance(doc, dict) or doc.get('format') != KEY_FILE_FORMAT:
        raise KeyFileError(f'key file {path}: expected "format": "{KEY_FILE_FORMAT}"')
    entries = doc.get('associations')
    if not isinstance(entries, dict) or set(entries) != set(DIRECTIONS):
        got = sorted(entries) if isinstance(entries, dict) else type(entries).__name__
        raise KeyFileError(f'key file {path}: "associations" must name exactly {list(DIRECTIONS)}, got {got}')
    assoc = {}
    for d in DIRECTIONS:
        e = entries[d]
        if not isinstance(e, dict) or set(e) != {'spi', 'key'}:
            raise KeyFileError(f'key file {path}: associations.{d} must be {{"spi": int, "key": hex}}')
        try:
            key = bytes.fromhex(e['key']) if isinstance(e['key'], str) else None
        except ValueError:
            key = None
        if key is None or len(key) != KEY_OCTETS:
            raise KeyFileError(f'key file {path}: associations.{d}.key must be {2 * KEY_OCTETS} hex digits')
        try:
            assoc[d] = SecurityAssociation(e['spi'], key)
        except SdlsError as exc:
            raise KeyFileError(f'key file {path}: associations.{d}: {exc}') from None
    if len({sa.spi for sa in assoc.values()}) != len(assoc):
        raise KeyFileError(f'key file {path}: the two directions need different SPIs')
    return KeyFile(path, assoc)
