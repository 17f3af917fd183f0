"""A private graph for each run: its own network namespace, or else a ROS domain of its own.

DDS discovers participants over UDP (and then may use shared memory between the ones it found).
A process in a network namespace of its own, with only its loopback interface up, discovers only
the processes in that namespace: the run's children inherit it, nothing outside can reach the
graph or be reached by it, whatever their ``ROS_DOMAIN_ID``.  That is the default of
``spacecraft run`` where the kernel lets the process create a namespace (``unshare(CLONE_NEWNET)``,
as root or with ``CAP_SYS_ADMIN``; :func:`enter_private_network`).

Fallback, where it does not: the run takes a ROS domain id that no other run on this machine
holds, by locking ``/tmp/spacecraft_nodes_domain_<id>.lock`` for its whole life
(:func:`claim_private_domain`); it refuses to start if none is free.  That keeps runs of this
project apart; a stranger that joins the same domain on purpose is then left to the run's roster
(:mod:`spacecraft_nodes.graph.trust`).

``spacecraft run --expose`` opts out of both and stays on the caller's ``ROS_DOMAIN_ID`` in the
host's network, so that ``spacecraft inject``, ``ros2 topic echo`` or Foxglove can reach the graph.

Call these at the start of the command, before rclpy is initialised (the namespace is the calling
thread's; every thread and process created afterwards inherits it).
"""
from __future__ import annotations

import ctypes
import errno
import fcntl
import os
import socket
import struct
from dataclasses import dataclass

__all__ = ['IsolationError', 'Isolation', 'enter_private_network', 'in_private_network', 'in_run_network',
           'claim_private_domain', 'private_graph', 'FALLBACK_DOMAIN_IDS']

CLONE_NEWNET = 0x40000000
_SIOCGIFFLAGS, _SIOCSIFFLAGS, _IFF_UP = 0x8913, 0x8914, 0x1
#: Domain ids the fallback claims: above the test suite's 1..100; 232 is the largest id whose
#: Fast DDS ports stay below 65536.
FALLBACK_DOMAIN_IDS = range(101, 233)
_held_locks: list = []   # the claimed domain's lock stays open (held) for the process's life
#: names the network namespace a run made (``net:[inode]``), for the processes it starts
PRIVATE_NETWORK_ENV = 'SPACECRAFT_PRIVATE_NETWORK'
_entered: list = []      # the namespace enter_private_network created ('net:[inode]')


class IsolationError(RuntimeError):
    """The run could not be given a private graph; the message says why in one line."""


@dataclass(frozen=True)
class Isolation:
    """How this run's graph is kept apart from others."""

    mode: str                 # 'netns' | 'domain' | 'exposed'
    domain_id: int
    detail: str = ''

    def describe(self) -> str:
        if self.mode == 'netns':
            return f'private graph: own network namespace (loopback only), ROS_DOMAIN_ID={self.domain_id}'
        if self.mode == 'domain':
            return (f'private graph: ROS_DOMAIN_ID={self.domain_id} claimed for this run '
                    f'(no network namespace: {self.detail})')
        if in_run_network():   # e.g. a formation's member, inside the formation's namespace
            return (f'exposed graph: ROS_DOMAIN_ID={self.domain_id} in a network namespace that '
                    f'other processes share (only they can see it; the run admits only its own publishers)')
        return (f'exposed graph: ROS_DOMAIN_ID={self.domain_id} in the host network; other '
                f'participants on this domain can see it (the run admits only its own publishers)')


def _bring_up_loopback() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        req = struct.pack('16sh14x', b'lo', 0)
        flags = struct.unpack('16sh14x', fcntl.ioctl(s, _SIOCGIFFLAGS, req))[1]
        fcntl.ioctl(s, _SIOCSIFFLAGS, struct.pack('16sh14x', b'lo', flags | _IFF_UP))


def enter_private_network() -> None:
    """Move this process into a new network namespace with its loopback up (Linux only).

    Raises :class:`IsolationError` when the kernel refuses (no privilege, no namespace support).
    """
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        unshare = libc.unshare
    except (OSError, AttributeError):
        raise IsolationError('unshare() is not available on this system') from None
    if unshare(CLONE_NEWNET) != 0:
        err = ctypes.get_errno()
        raise IsolationError(f'unshare(CLONE_NEWNET) failed: {os.strerror(err)}'
                             + (' (needs root or CAP_SYS_ADMIN)' if err == errno.EPERM else ''))
    try:
        _bring_up_loopback()
    except OSError as exc:
        raise IsolationError(f'cannot bring up the loopback interface in the new namespace: {exc.strerror}') from None
    _entered.append(os.readlink('/proc/thread-self/ns/net'))
    os.environ[PRIVATE_NETWORK_ENV] = _entered[-1]   # for the processes this one starts


def in_run_network() -> bool:
    """Is this process in a network namespace that a run made (:func:`enter_private_network`, in
    this process or in the parent that started it, e.g. a formation's members)?"""
    made = os.environ.get(PRIVATE_NETWORK_ENV)
    try:
        return bool(made) and os.readlink('/proc/self/ns/net') == made
    except OSError:
        return False


def in_private_network() -> bool:
    """Is the calling thread in the namespace that :func:`enter_private_network` made?"""
    try:
        return bool(_entered) and os.readlink('/proc/thread-self/ns/net') == _entered[-1]
    except OSError:
        return False


def claim_private_domain(ids=FALLBACK_DOMAIN_IDS, lock_dir: str = '/tmp') -> int:
    """Lock the first free ``<lock_dir>/spacecraft_nodes_domain_<id>.lock`` of ``ids`` and return
    the id; the lock is held until this process exits.  Raises :class:`IsolationError` if none."""
    for i in ids:
        fh = open(os.path.join(lock_dir, f'spacecraft_nodes_domain_{i}.lock'), 'w')
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        _held_locks.append(fh)
        return i
    raise IsolationError(f'no free ROS domain id in {ids.start}..{ids.stop - 1} for a private graph; '
                         f'wait for another run to end or use --expose')


def private_graph(expose: bool = False, environ=None) -> Isolation:
    """Isolate the run about to start (see the module docstring) and set ``ROS_DOMAIN_ID``.

    ``environ`` (default ``os.environ``) is updated with the domain id the run must use.
    """
    environ = os.environ if environ is None else environ
    domain = int(environ.get('ROS_DOMAIN_ID', '0') or 0)
    if expose:
        return Isolation('exposed', domain)
    try:
        enter_private_network()
        return Isolation('netns', domain)
    except IsolationError as exc:
        reason = str(exc)
    domain = claim_private_domain()
    environ['ROS_DOMAIN_ID'] = str(domain)
    return Isolation('domain', domain, reason)
