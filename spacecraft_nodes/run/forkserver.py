"""Starting a node process of a multi-process run: forked from this process, or spawned anew.

Why fork: a node process started as ``python -m spacecraft_nodes.graph.<role>_node`` spends about
0.5-0.6 s of CPU importing rclpy, numpy, scipy, the message types and the layers before it
creates its node, and a run starts three or four of them at once (on two cores about a second of
wall time, measured here).  The orchestrator has imported most of that already; it imports the
node modules once more (:func:`preload`) and then forks each node process (:func:`fork`), which
starts creating its node within milliseconds.  The child does what the command line would: the
same module's ``main`` with the same ``--ros-args`` (params file, ``__node`` remap), its
standard output and error in its log file, the environment given, the ``preexec`` function
(the death signal, a host segment's network namespace) called first, and it ends with
``os._exit`` (never running the parent's ``atexit`` handlers or ``finally`` blocks).  It shows
its command line (``ps``, ``pgrep -f <module>``) as far as the orchestrator's is long.

When not (:func:`fork_refusal` says why, and :func:`spawn` then starts the command line with
``subprocess.Popen``, as before):

* the middleware has been initialised in this process (a node created under ``rclpy.init``,
  even if destroyed and shut down since): Fast DDS keeps threads and sockets of its own past a
  shutdown, and a child forked after that never matched any endpoint (measured here: none of
  six such children, with the parent's context shut down or still open, was ever received).
  The orchestrator therefore forks before its own ``rclpy.init``; a second run in the same
  process (the test suite) spawns.  Only ``rmw_fastrtps_cpp`` is forked: whether another
  middleware was initialised is not known here.
* another Python thread is running (the live view's server, a packet bridge): a lock that thread
  holds at the fork (the logging module's, an allocator's) stays held forever in the child.
* ``os.fork`` does not exist, or ``SPACECRAFT_NODES_START_METHOD=subprocess`` asks for the
  command line (``scripts/bench_startup.py`` compares the two that way).

Inherited descriptors: the spawned child gets stdin from ``/dev/null``, its log as stdout and
stderr, and ``pass_fds``; the forked child gets the same three and keeps every descriptor of
this process open until it has run ``preexec`` (which may need them: the network namespaces of
``--hosts``), then closes all but ``pass_fds``, which keep their numbers.
"""
from __future__ import annotations

import importlib
import io
import os
import signal
import subprocess
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

__all__ = ['ChildSpec', 'ForkedChild', 'fork', 'fork_refusal', 'preload', 'spawn', 'START_METHOD_ENV',
           'START_METHODS']

#: Environment variable choosing how node processes start: ``auto`` (fork where it is safe,
#: the default), ``fork`` (the same: never forks where it is unsafe) or ``subprocess``.
START_METHOD_ENV = 'SPACECRAFT_NODES_START_METHOD'
START_METHODS = ('auto', 'fork', 'subprocess')
# A library rmw_fastrtps_cpp's init loads (the graph cache's type support), which ``import rclpy``
# does not: its presence in this process's memory map says the middleware was initialised here.
_RMW_INIT_MARK = 'librmw_dds_common__rosidl_typesupport_fastrtps_cpp'
#: The middleware whose state after an init is known (by that mark); others are never forked.
_FORKABLE_RMW = 'rmw_fastrtps_cpp'
_WAIT_POLL_S = 0.005


@dataclass
class ChildSpec:
    """One node process: ``python -m module *ros_args`` with ``env``, output to ``log``.

    The one place where a child's environment, start hook and inherited descriptors are set up,
    honoured alike by the forked and the spawned child."""

    module: str
    ros_args: list
    env: dict
    log: Path
    preexec: Callable[[], None] | None = None
    pass_fds: tuple = field(default_factory=tuple)

    def argv(self) -> list:
        return [sys.executable, '-m', self.module, *self.ros_args]


def fork_refusal(method: str | None = None) -> str:
    """Why a node process cannot be forked from this process now ('' when it can)."""
    method = method or os.environ.get(START_METHOD_ENV, 'auto') or 'auto'
    if method not in START_METHODS:
        return f'{START_METHOD_ENV}={method!r} is not one of {", ".join(START_METHODS)}'
    if method == 'subprocess':
        return f'{START_METHOD_ENV}=subprocess'
    if not hasattr(os, 'fork'):
        return 'os.fork is not available'
    rmw = os.environ.get('RMW_IMPLEMENTATION', _FORKABLE_RMW) or _FORKABLE_RMW
    if rmw != _FORKABLE_RMW:
        return f'RMW_IMPLEMENTATION={rmw} (only {_FORKABLE_RMW} is known to fork safely)'
    if threading.active_count() > 1:
        return 'other Python threads are running in this process'
    try:
        with open('/proc/self/maps') as maps:
            if any(_RMW_INIT_MARK in line for line in maps):
                return 'the middleware was initialised in this process'
    except OSError:
        return 'cannot read /proc/self/maps to tell whether the middleware was initialised'
    return ''


def preload(modules) -> None:
    """Import ``modules`` here, so that forked children find them imported.  A module that fails
    to import is left to its child, which reports the error in its log and exits with code 1."""
    for module in modules:
        try:
            importlib.import_module(module)
        except Exception:
            pass


class ForkedChild:
    """A forked node process, with the part of :class:`subprocess.Popen`'s interface the
    orchestrator uses: ``pid``, ``returncode`` (negative: killed by that signal), ``poll``,
    ``wait``, ``send_signal``, ``kill``, ``terminate``."""

    def __init__(self, pid: int, args):
        self.pid = pid
        self.args = args
        self.returncode = None

    def poll(self):
        if self.returncode is None:
            try:
                pid, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:   # reaped elsewhere: its status is lost
                self.returncode = 1
                return self.returncode
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None):
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if deadline is not None and time.monotonic() >= deadline:
                raise subprocess.TimeoutExpired(self.args, timeout)
            time.sleep(_WAIT_POLL_S)
        return self.returncode

    def send_signal(self, sig) -> None:
        if self.poll() is None:
            try:
                os.kill(self.pid, sig)
            except ProcessLookupError:
                pass

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)


def spawn(spec: ChildSpec):
    """Start ``spec``'s process as its command line (:class:`subprocess.Popen`)."""
    with open(spec.log, 'wb') as log:
        return subprocess.Popen(spec.argv(), stdin=subprocess.DEVNULL, stdout=log,
                                stderr=subprocess.STDOUT, env=spec.env, preexec_fn=spec.preexec,
                                pass_fds=tuple(spec.pass_fds))


def fork(spec: ChildSpec) -> ForkedChild:
    """Fork ``spec``'s process (after :func:`fork_refusal` said it may): the child runs
    ``preexec`` (the orchestrator's arms the death signal), opens its log and runs the module's
    ``main``, then exits with ``os._exit``."""
    for stream in (sys.stdout, sys.stderr):   # nothing buffered here is written twice
        try:
            stream.flush()
        except (AttributeError, ValueError, OSError):
            pass
    parent = os.getpid()
    pid = os.fork()
    if pid:
        return ForkedChild(pid, spec.argv())
    _child_main(spec, parent)   # never returns


def _set_command_line(argv) -> None:
    """Show ``argv`` as this process's command line (``ps``, ``pgrep -f``), as far as the
    command line it was started with is long (the rest is cut off); its name (``comm``) becomes
    the module's last part.  The orchestrator's command line, which a forked child would show
    otherwise, names no node.  Rewrites the kernel's argument area in place, as setproctitle
    does; Python has copied its arguments out of it at start-up."""
    import ctypes

    try:
        fields = Path('/proc/self/stat').read_text().rsplit(')', 1)[1].split()
        start, end = int(fields[45]), int(fields[46])   # arg_start, arg_end (fields 48, 49)
        libc = ctypes.CDLL(None)
        name = argv[2].rsplit('.', 1)[-1].encode()[:15] if len(argv) > 2 else b''
        if name:
            libc.prctl(15, ctypes.c_char_p(name), 0, 0, 0)   # PR_SET_NAME
    except (OSError, IndexError, ValueError, AttributeError):
        return
    size = end - start
    if size <= 1:
        return
    text = b'\0'.join(str(a).encode(errors='replace') for a in argv)[:size - 1]
    ctypes.memmove(start, text.ljust(size, b'\0'), size)


def _close_inherited(keep) -> None:
    """Close every descriptor above stderr but ``keep``, as a spawned child has them
    (``close_fds``): a sibling's ack socket or the parent's files held open here would outlive
    their owner, so a peer's end would never read as closed."""
    keep = sorted(int(fd) for fd in keep if int(fd) > 2)
    low = 3
    for fd in keep + [os.sysconf('SC_OPEN_MAX')]:
        if low < fd:
            os.closerange(low, fd)
        low = fd + 1


def _child_main(spec: ChildSpec, parent: int) -> None:
    code = 1
    try:
        _set_command_line(spec.argv())
        # the signal dispositions of a fresh interpreter (the parent's handlers note stop
        # signals in its own lists; the node's main installs its own)
        signal.set_wakeup_fd(-1)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        for sig in (signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, signal.SIG_DFL)
        if spec.preexec is not None:
            spec.preexec()
        if os.getppid() != parent:   # the parent died before the death signal was armed
            os._exit(1)
        _close_inherited(spec.pass_fds)
        log_fd = os.open(spec.log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.dup2(log_fd, 1)
        os.dup2(log_fd, 2)
        os.close(null)
        os.close(log_fd)
        sys.stdin = io.TextIOWrapper(io.FileIO(0, 'r', closefd=False))
        sys.stdout = io.TextIOWrapper(io.FileIO(1, 'w', closefd=False), line_buffering=True)
        sys.stderr = io.TextIOWrapper(io.FileIO(2, 'w', closefd=False), line_buffering=True,
                                      errors='backslashreplace')
        os.environ.clear()
        os.environ.update(spec.env)
        for fd in spec.pass_fds:
            os.set_inheritable(fd, True)
        sys.argv = [spec.module, *spec.ros_args]
        main = importlib.import_module(spec.module).main
        main(args=[spec.module, *spec.ros_args])
        code = 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BaseException:   # what the interpreter prints for an uncaught exception, exit code 1
        try:
            traceback.print_exc()
        except BaseException:
            pass
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except BaseException:
                pass
        os._exit(code)
