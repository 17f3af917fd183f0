"""Ground and space on separate hosts: three network namespaces, joined only through the link's.

``spacecraft run SCENARIO --hosts split`` places each node process in the network namespace of its
*segment* (:data:`SEGMENT_OF_ROLE`)::

    space ns                    link ns (the orchestrator's own)             ground ns
    plant, uio, detector  <-->  network node, sim_driver, recorder     <-->  controller,
    10.200.1.2     veth 'link0' / 'space0' 10.200.1.1                         secure_estimator,
                                10.200.2.1 'ground0' / veth 'link0' 10.200.2.2  encoding_detector

The space and ground namespaces each have one veth pair, to the link namespace; the link namespace
forwards no IP packets (``net.ipv4.ip_forward = 0``), so a packet from one segment can reach the
other only if a process in the link namespace receives it and sends something itself: the network
node at the application layer.  DDS runs over UDPv4 only (``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``):
the shared-memory transport would otherwise join two participants of one machine whatever their
network namespaces.

The segment of a role follows from where its inputs are: the UIO and its detector judge the
plant's own measurement and held torque (``/plant/measurement``, ``/plant/torque_applied``), which
never cross the link, so they are the spacecraft's on-board fault diagnosis; the secure estimator
and the encoding detector judge what the ground received.  :func:`placement` checks this against
the run's contract: no topic may go from a space role to a ground role (or back) without the link
or the orchestrator at one end.

The orchestrator (lockstep driver, ``/clock``, recorder) lives in the link namespace, the one place
that reaches every node.  That path carries no loop data: the driver publishes only the clock, the
reference and the relayed commands, the recorder publishes nothing, and the run's roster
(:mod:`spacecraft_nodes.graph.trust`) is on, so the recorder and the network node admit a loop
topic only from the participant that proved a role the contract lets publish it.  Each node's
``graph_roles`` is the part of the graph it can reach (its segment, the link's and the
orchestrator), so it waits only for peers it can see.

Discovery across the segments is set in one place, :data:`DISCOVERY_MODES` (``--discovery``):

``multicast``  ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``: SPDP multicast on each veth;
``static``     ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and ``ROS_STATIC_PEERS``: each segment
               names the link's address on its side, the link names both segments;
``server``     the ``fast-discovery-server`` of the Fast DDS wheel in the link namespace, and
               ``ROS_DISCOVERY_SERVER`` in every segment (its address as the segment sees it).

The namespaces are unnamed (no ``/run/netns`` entry): this process holds each by an open file
descriptor, and the node processes by living in it, so both disappear, veth pairs included, when
this process and its children have ended, even after a SIGKILL.  :meth:`SplitHosts.close` also
deletes the veth pairs and closes the descriptors itself.  Nothing is ever created in the host's
namespace: :meth:`SplitHosts.open` refuses to run there.

A packet-level link, optionally (``--packet-loss P --packet-delay-ms D``): each segment's veth
pair then ends in a port of a userspace layer-2 bridge (:mod:`spacecraft_nodes.run.l2_bridge`) in
the link namespace, which drops and delays Ethernet frames on their way to the link's interface.

What the namespaces do not separate: the network node is one DDS participant on both veth pairs,
so a stranger on either side can subscribe to what the link delivers to the other side (it cannot
inject: the roster refuses it); and processes of one machine share its files and ``/dev/shm``.

Real hosts (``--hosts space|ground|link``, :class:`HostSegment`): each machine starts only its
segment's nodes, the link machine the orchestrator too; the hosts share the run's secrets through
a ``--secrets`` directory (:func:`write_shared_secrets`) and name each other in ``--discovery
MODE=ADDRESSES`` (:func:`parse_discovery`).
"""
from __future__ import annotations

import ctypes
import fcntl
import json
import os
import shutil
import signal
import socket
import struct
import subprocess
import sys
import sysconfig
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from spacecraft_nodes.errors import SpacecraftNodesError
from spacecraft_nodes.run import isolation

__all__ = ['HostsError', 'SEGMENTS', 'SEGMENT_OF_ROLE', 'DISCOVERY_MODES', 'HOSTS_MODES',
           'DISCOVERY_SERVER_PORT', 'ADDRESSES', 'SegmentAddresses', 'placement', 'reachable_roles',
           'discovery_environment', 'parse_discovery', 'SplitHosts', 'HostSegment', 'write_shared_secrets',
           'load_shared_secrets', 'from_arguments', 'shared_secrets', 'run_segment']

#: The segments, space to ground; ``link`` holds the network node and the orchestrator.
SEGMENTS = ('space', 'link', 'ground')
#: The home of every graph role (the orchestrator's ``sim_driver`` and ``recorder`` are ``link``).
SEGMENT_OF_ROLE = {
    'plant': 'space', 'uio': 'space', 'detector': 'space',
    'network': 'link', 'sim_driver': 'link', 'recorder': 'link',
    'controller': 'ground', 'secure_estimator': 'ground', 'encoding_detector': 'ground',
}
DISCOVERY_MODES = ('multicast', 'static', 'server')
#: ``--hosts``: ``single`` (every node in one namespace), ``split`` (:class:`SplitHosts`) or one
#: segment on this one of several real hosts (:class:`HostSegment`).
HOSTS_MODES = ('single', 'split', 'space', 'ground', 'link')
DISCOVERY_SERVER_PORT = 11811
_CLONE_NEWNET = 0x40000000
_LINK_IFACE = 'link0'           # a segment's end of its veth pair
_SIOCGIFFLAGS, _IFF_RUNNING = 0x8913, 0x40


class HostsError(SpacecraftNodesError):
    """The segments cannot be placed or their namespaces cannot be built; one line saying why."""


@dataclass(frozen=True)
class SegmentAddresses:
    """The IPv4 addresses of one segment's veth pair: its own end and the link's end."""

    segment: str
    subnet: int            # the third octet of 10.200.<subnet>.0/24

    @property
    def own(self) -> str:
        return f'10.200.{self.subnet}.2'

    @property
    def link_side(self) -> str:
        return f'10.200.{self.subnet}.1'

    @property
    def link_iface(self) -> str:
        """The name of the link namespace's end of this segment's veth pair."""
        return f'{self.segment}0'


ADDRESSES = {'space': SegmentAddresses('space', 1), 'ground': SegmentAddresses('ground', 2)}
#: How long a veth pair may take to report its carrier (the kernel's link watch delays the first
#: event by up to a second; Fast DDS takes the interfaces it finds running at start).
CARRIER_TIMEOUT_S = 5.0


def placement(roles, topics) -> dict[str, str]:
    """``{role: segment}`` for the running ``roles`` (the orchestrator's included).

    ``topics``: the run's contract topics (:class:`~spacecraft_nodes.graph.contract.TopicSpec`,
    with the scenario's flags resolved).  Raises :class:`HostsError` for a role without a segment,
    or for a topic that one running role publishes and another subscribes to across the link
    without passing through the link segment (it could not be delivered).
    """
    roles = set(roles) | {'sim_driver', 'recorder'}
    unknown = sorted(r for r in roles if r not in SEGMENT_OF_ROLE)
    if unknown:
        raise HostsError(f'--hosts split: role(s) {", ".join(unknown)} have no segment; give each a '
                         f'home in spacecraft_nodes.run.hosts.SEGMENT_OF_ROLE')
    seg = {r: SEGMENT_OF_ROLE[r] for r in roles}
    for t in topics:
        for pub in (r for r in t.publishers if r in roles):
            for sub in (r for r in t.barrier_subscribers if r in roles):
                if {seg[pub], seg[sub]} == {'space', 'ground'}:
                    raise HostsError(f'--hosts split: {t.name} goes from {pub} ({seg[pub]}) to {sub} '
                                     f'({seg[sub]}) without the link; only the network node joins '
                                     f'the segments')
    return seg


def reachable_roles(role: str, seg: dict[str, str]) -> list[str]:
    """The running roles that ``role`` can reach: those of its own segment and of the link's."""
    home = seg[role]
    return sorted(r for r, s in seg.items() if s in (home, 'link') or home == 'link')


def discovery_environment(mode: str, segment: str, env: dict, addresses: tuple[str, ...] = ()) -> dict:
    """``env`` with the discovery settings of ``segment`` for ``mode`` (module docstring).

    ``addresses``: on real hosts, the other hosts (``static``) or the discovery server's
    ``host[:port]`` (``server``); without them, the addresses of the split run's veth pairs.
    """
    if mode not in DISCOVERY_MODES:
        raise HostsError(f'--discovery must be one of {", ".join(DISCOVERY_MODES)}, got {mode!r}')
    env = dict(env)
    for key in ('ROS_STATIC_PEERS', 'ROS_DISCOVERY_SERVER'):
        env.pop(key, None)
    env['FASTDDS_BUILTIN_TRANSPORTS'] = 'UDPv4'
    if addresses:
        peers, server = list(addresses), addresses[0]
    elif segment == 'link':
        peers, server = [a.own for a in ADDRESSES.values()], '127.0.0.1'
    else:
        peers, server = [ADDRESSES[segment].link_side], ADDRESSES[segment].link_side
    if mode == 'server' and ':' not in server:
        server = f'{server}:{DISCOVERY_SERVER_PORT}'
    if mode == 'multicast':
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
    elif mode == 'static':
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        env['ROS_STATIC_PEERS'] = ';'.join(peers)
    else:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
        env['ROS_DISCOVERY_SERVER'] = server
    return env


def parse_discovery(text: str | None, hosts_mode: str) -> tuple[str, tuple[str, ...]]:
    """``--discovery`` of ``--hosts hosts_mode``: ``MODE`` or, on real hosts, ``MODE=ADDR[,ADDR]``
    -> ``(mode, addresses)``.  ``static=`` names the other hosts, ``server=`` the discovery
    server's ``host[:port]`` (``--hosts link`` with plain ``server`` runs it)."""
    mode, _, rest = (text or 'multicast').partition('=')
    addresses = tuple(a.strip() for a in rest.split(',') if a.strip())
    if mode not in DISCOVERY_MODES:
        raise HostsError(f'--discovery must be one of {", ".join(DISCOVERY_MODES)} (with =ADDRESSES on '
                         f'real hosts), got {text!r}')
    if hosts_mode == 'split' and addresses:
        raise HostsError('--hosts split sets the addresses itself: give --discovery without =ADDRESSES')
    if mode == 'multicast' and addresses:
        raise HostsError('--discovery multicast takes no addresses')
    if hosts_mode in ('space', 'ground') and mode != 'multicast' and not addresses:
        raise HostsError(f'--hosts {hosts_mode} --discovery {mode}: name the ' +
                         ('other hosts, static=IP[,IP...]' if mode == 'static' else
                          'discovery server, server=HOST[:PORT]'))
    if hosts_mode == 'link' and mode == 'static' and not addresses:
        raise HostsError('--hosts link --discovery static: name the other hosts, static=IP[,IP...]')
    return mode, addresses


def _libc():
    try:
        return ctypes.CDLL(None, use_errno=True)
    except OSError:
        raise HostsError('--hosts split: the C library cannot be loaded') from None


def _wait_for_carrier(iface: str, timeout_s: float = CARRIER_TIMEOUT_S) -> None:
    """Wait until ``iface`` (in this thread's namespace) is running (``IFF_RUNNING``: up, with
    its carrier), or raise :class:`HostsError`."""
    deadline = time.monotonic() + timeout_s
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        req = struct.pack('16sh14x', iface.encode(), 0)
        while True:
            flags = struct.unpack('16sh14x', fcntl.ioctl(s, _SIOCGIFFLAGS, req))[1]
            if flags & _IFF_RUNNING:
                return
            if time.monotonic() > deadline:
                raise HostsError(f'--hosts split: the veth {iface} has no carrier after {timeout_s:g} s')
            time.sleep(0.01)


#: A reliable writer's heartbeat period on a lossy packet link (Fast DDS's default is 3 s: a lost
#: packet would hold the lockstep that long, or past the stall timeout if its repair is lost too).
LOSSY_LINK_HEARTBEAT_S = 0.05


def _shipped_profile() -> str:
    from importlib import resources

    return str(resources.files('spacecraft_nodes') / 'config' / 'fastdds_profile.xml')


def lossy_link_profile(base: str, out: Path) -> Path:
    """Write to ``out`` the Fast DDS profile file ``base`` plus a default writer profile with a
    heartbeat every :data:`LOSSY_LINK_HEARTBEAT_S` (unless ``base`` has a default writer)."""
    import xml.etree.ElementTree as ET

    ns = 'http://www.eprosima.com'
    ET.register_namespace('', ns)
    tree = ET.parse(base)
    profiles = tree.getroot().find(f'{{{ns}}}profiles')
    if profiles is None:
        raise HostsError(f'{base}: no <profiles> element in this Fast DDS profile file')
    if not any(w.get('is_default_profile') == 'true' for w in profiles.findall(f'{{{ns}}}data_writer')):
        writer = ET.SubElement(profiles, f'{{{ns}}}data_writer',
                               {'profile_name': 'spacecraft_nodes_lossy_link_writer', 'is_default_profile': 'true'})
        period = ET.SubElement(ET.SubElement(writer, f'{{{ns}}}times'), f'{{{ns}}}heartbeat_period')
        sec, nsec = divmod(round(LOSSY_LINK_HEARTBEAT_S * 1e9), 1_000_000_000)
        ET.SubElement(period, f'{{{ns}}}sec').text = str(sec)
        ET.SubElement(period, f'{{{ns}}}nanosec').text = str(nsec)
    tree.write(out, encoding='UTF-8', xml_declaration=True)
    return out


def _discovery_server_command() -> tuple[list[str], dict]:
    """The wheel's ``fast-discovery-server`` (index 42 = 'server' in its dispatcher) and the
    library path it needs (the wheel's ``lib`` and ``ros_fastdds.libs``)."""
    exe = Path(sys.executable).parent / 'fast-discovery-server'
    if not exe.exists():
        found = shutil.which('fast-discovery-server')
        if found is None:
            raise HostsError('--discovery server: fast-discovery-server not found (it ships in the '
                             'ros-fastdds wheel, beside the Python executable)')
        exe = Path(found)
    libs = [str(Path(sys.prefix) / 'lib'), str(Path(sysconfig.get_paths()['purelib']) / 'ros_fastdds.libs')]
    old = os.environ.get('LD_LIBRARY_PATH')
    return [str(exe), '42', '-p', str(DISCOVERY_SERVER_PORT)], {
        'LD_LIBRARY_PATH': ':'.join(libs + ([old] if old else []))}


def _scenario_roles_and_topics(scenario):
    from spacecraft_nodes.graph.contract import load_contract
    from spacecraft_nodes.run.orchestrator import scenario_enables, scenario_flags, scenario_roles

    contract = load_contract().resolved(scenario_flags(scenario))
    return scenario_roles(scenario), contract.active_topics(scenario_enables(scenario))


class _Segments:
    """Where each role runs and how it discovers the others (shared by :class:`SplitHosts` and
    :class:`HostSegment`): the orchestrator asks :meth:`local_roles`, :meth:`graph_roles`,
    :meth:`environment` and :meth:`preexec`, and calls :meth:`open`, :meth:`start_discovery` and
    :meth:`close`."""

    here = 'link'     # the segment of this process
    label = 'split'   # what ``--hosts`` said

    def __init__(self, roles, topics, discovery: str = 'multicast', addresses: tuple[str, ...] = ()):
        self.segment_of = placement(roles, topics)
        if discovery not in DISCOVERY_MODES:
            raise HostsError(f'--discovery must be one of {", ".join(DISCOVERY_MODES)}, got {discovery!r}')
        self.discovery = discovery
        self.addresses = tuple(addresses)
        self._server: subprocess.Popen | None = None
        self._saved_env: dict | None = None

    @classmethod
    def for_scenario(cls, scenario, *args, **kwargs):
        """For ``scenario``'s run: its roles, and its topics with its flags resolved."""
        return cls(*_scenario_roles_and_topics(scenario), *args, **kwargs)

    def local_roles(self, roles) -> list[str]:
        """Which of the run's ``roles`` this process starts."""
        return list(roles)

    def _configure_this_process(self) -> None:
        self._saved_env = {k: os.environ.get(k) for k in
                           ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_STATIC_PEERS', 'ROS_DISCOVERY_SERVER',
                            'FASTDDS_BUILTIN_TRANSPORTS', 'FASTDDS_DEFAULT_PROFILES_FILE')}
        os.environ.update(discovery_environment(self.discovery, self.here, {}, self._addresses_of(self.here)))

    def _addresses_of(self, segment: str) -> tuple[str, ...]:
        return self.addresses

    def _restore_this_process(self) -> None:
        if self._saved_env is not None:
            for k, v in self._saved_env.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
            self._saved_env = None

    def _stop_server(self) -> None:
        if self._server is not None:
            self._server, server = None, self._server
            server.send_signal(signal.SIGINT)
            try:
                server.wait(3.0)
            except subprocess.TimeoutExpired:
                server.kill()
                server.wait()

    def start_discovery(self, log_dir: Path) -> None:
        """With ``--discovery server`` (and no server named), start the discovery server in the
        link segment (its output in ``log_dir/discovery_server.log``); the participants find it
        once it is up."""
        from spacecraft_nodes.run.orchestrator import _die_with_parent

        if self.discovery != 'server' or self.addresses or self.here != 'link' or self._server is not None:
            return
        cmd, extra = _discovery_server_command()
        log_dir.mkdir(parents=True, exist_ok=True)
        with open(log_dir / 'discovery_server.log', 'wb') as log:
            self._server = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                            env={**os.environ, **extra}, preexec_fn=_die_with_parent)

    def segment(self, role: str) -> str:
        return self.segment_of[role]

    def graph_roles(self, role: str) -> list[str]:
        """The ``graph_roles`` parameter of ``role``'s node: the roles it can reach, without the
        orchestrator's (which every node adds itself)."""
        return [r for r in reachable_roles(role, self.segment_of) if r not in ('sim_driver', 'recorder')]

    def environment(self, role: str, env: dict) -> dict:
        """The environment of ``role``'s process: ``env`` with its segment's discovery settings."""
        seg = self.segment_of[role]
        return discovery_environment(self.discovery, seg, env, self._addresses_of(seg))

    def preexec(self, role: str):
        from spacecraft_nodes.run.orchestrator import _die_with_parent

        return _die_with_parent


class SplitHosts(_Segments):
    """The namespaces of a split run: :meth:`open` builds them, :meth:`close` takes them down.

    ``roles`` and ``topics`` are the run's (see :func:`placement`); ``discovery`` one of
    :data:`DISCOVERY_MODES`; ``packet_link`` an optional
    :class:`~spacecraft_nodes.run.l2_bridge.PacketLink` whose loss draws come from ``seed`` (the
    scenario's).  Between the two, :meth:`environment` and :meth:`preexec` tell the orchestrator
    how to start a role's process in its segment; the calling process is the link segment.
    """

    def __init__(self, roles, topics, discovery: str = 'multicast', packet_link=None, seed: int = 0):
        super().__init__(roles, topics, discovery)
        self.packet_link = packet_link if packet_link is not None and packet_link.active else None
        self.seed = seed
        self.packet_counts: dict = {}      # the bridge's, after close() (packet_link only)
        self._fds: dict[str, int] = {}
        self._veths: list[str] = []
        self._bridge: subprocess.Popen | None = None
        self._profile_dir = None

    def _addresses_of(self, segment: str) -> tuple[str, ...]:
        return ()       # the veth pairs' (discovery_environment)

    # -- build -----------------------------------------------------------------------------------
    def open(self) -> None:
        """Build the space and ground namespaces and their veth pairs (with ``packet_link``, the
        bridge on them too) and configure this process's (the link's) discovery.  On failure
        everything built so far is taken down again and :class:`HostsError` raised."""
        ip = shutil.which('ip')
        if ip is None:
            raise HostsError('--hosts split needs the ip command (iproute2)')
        if not isolation.in_private_network():
            raise HostsError('--hosts split must run in a private network namespace of its own, '
                             'never in the host\'s (spacecraft run enters one first)')
        try:
            self._run(ip, 'link', 'set', 'lo', 'up')
            self._forward_nothing()
            bridged = self.packet_link is not None
            for name, addr in ADDRESSES.items():
                # the segment's veth pair ends here in its link interface, or in a bridge port
                port = addr.link_iface + ('b' if bridged else '')
                self._fds[name] = self._new_segment(ip, addr, port)
                self._veths.append(port)
                if bridged:   # the link interface, paired with the bridge's other port
                    self._run(ip, 'link', 'add', addr.link_iface, 'type', 'veth', 'peer', 'name',
                              addr.link_iface + 'p')
                    self._veths.append(addr.link_iface)
                    for iface in (port, addr.link_iface + 'p'):
                        self._run(ip, 'link', 'set', iface, 'up')
                self._run(ip, 'addr', 'add', f'{addr.link_side}/24', 'dev', addr.link_iface)
                self._run(ip, 'link', 'set', addr.link_iface, 'up')
            for addr in ADDRESSES.values():
                for iface in (addr.link_iface,) + ((addr.link_iface + 'b', addr.link_iface + 'p') if bridged else ()):
                    _wait_for_carrier(iface)
            self._configure_this_process()
            if bridged:
                self._start_bridge()
                self._profile_dir = tempfile.TemporaryDirectory(prefix='spacecraft_hosts_')
                os.environ['FASTDDS_DEFAULT_PROFILES_FILE'] = str(lossy_link_profile(
                    os.environ.get('FASTDDS_DEFAULT_PROFILES_FILE') or _shipped_profile(),
                    Path(self._profile_dir.name) / 'fastdds_profile.xml'))
        except BaseException:
            self.close()
            raise

    @staticmethod
    def _run(*cmd: str) -> None:
        out = subprocess.run(cmd, capture_output=True, text=True)
        if out.returncode != 0:
            raise HostsError(f'--hosts split: `{" ".join(cmd[1:] if cmd[0].endswith("ip") else cmd)}` '
                             f'failed: {(out.stderr or out.stdout).strip().splitlines()[-1:] or ["?"]}'[:300])

    @staticmethod
    def _forward_nothing() -> None:
        """No IP forwarding in the link namespace (a new namespace starts so; say it anyway)."""
        for path in ('/proc/sys/net/ipv4/ip_forward', '/proc/sys/net/ipv4/conf/all/forwarding'):
            try:
                with open(path, 'w') as fh:
                    fh.write('0')
            except OSError as exc:
                raise HostsError(f'--hosts split: cannot switch off forwarding ({path}: {exc.strerror})') from None

    def _start_bridge(self) -> None:
        """Start :mod:`spacecraft_nodes.run.l2_bridge` between each segment's port and the link
        interface's partner; return once it has bound its ports."""
        from spacecraft_nodes.run.orchestrator import _die_with_parent

        pairs = sum((['--pair', f'{a.link_iface}b:{a.link_iface}p'] for a in ADDRESSES.values()), [])
        self._bridge = subprocess.Popen(
            [sys.executable, '-m', 'spacecraft_nodes.run.l2_bridge', *pairs,
             '--loss', repr(self.packet_link.loss_probability), '--delay-ms', repr(self.packet_link.delay_ms),
             '--seed', str(self.seed)], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True, preexec_fn=_die_with_parent)
        first = self._bridge.stdout.readline().strip()
        if first != 'l2_bridge: up':
            raise HostsError(f'--packet-loss/--packet-delay-ms: the bridge did not start: {first or "no output"}'[:300])

    def _stop_bridge(self) -> None:
        if self._bridge is None:
            return
        self._bridge, bridge = None, self._bridge
        bridge.send_signal(signal.SIGTERM)
        try:
            out = bridge.communicate(timeout=5.0)[0]
        except subprocess.TimeoutExpired:
            bridge.kill()
            out = bridge.communicate()[0]
        for line in out.splitlines():
            if line.startswith('l2_bridge: {'):
                self.packet_counts = json.loads(line.split(': ', 1)[1])

    def _new_segment(self, ip: str, addr: SegmentAddresses, peer: str) -> int:
        """Make one segment's namespace in a thread of its own (a namespace is a thread's), with
        its loopback and its end of the veth pair up; return a descriptor that keeps it alive."""
        result: dict = {}

        def build():
            try:
                libc = _libc()
                if libc.unshare(_CLONE_NEWNET) != 0:
                    err = ctypes.get_errno()
                    raise HostsError(f'--hosts split: unshare(CLONE_NEWNET) failed: {os.strerror(err)}')
                fd = os.open('/proc/thread-self/ns/net', os.O_RDONLY | os.O_CLOEXEC)
                result['fd'] = fd
                self._run(ip, 'link', 'set', 'lo', 'up')
                # the peer end goes to the namespace of this process's main thread: the link's
                self._run(ip, 'link', 'add', _LINK_IFACE, 'type', 'veth', 'peer', 'name', peer,
                          'netns', str(os.getpid()))
                self._run(ip, 'addr', 'add', f'{addr.own}/24', 'dev', _LINK_IFACE)
                self._run(ip, 'link', 'set', _LINK_IFACE, 'up')
            except BaseException as exc:    # re-raised in the calling thread
                result['error'] = exc

        t = threading.Thread(target=build, name=f'netns-{addr.segment}')
        t.start()
        t.join()
        if 'error' in result:
            if 'fd' in result:
                os.close(result['fd'])
            raise result['error']
        return result['fd']

    def preexec(self, role: str):
        """The function a ``subprocess.Popen`` of ``role`` runs before exec: enter the role's
        namespace (none to enter for the link's), then end with this process."""
        from spacecraft_nodes.run.orchestrator import _die_with_parent

        fd = self._fds.get(self.segment_of[role])
        setns = _libc().setns        # looked up before the fork: the child only calls

        def enter():
            if fd is not None and setns(fd, _CLONE_NEWNET) != 0:
                raise OSError(ctypes.get_errno(), f'setns into the {self.segment_of[role]} namespace failed')
            _die_with_parent()

        return enter

    def netns_path(self, segment: str) -> str:
        """A path naming ``segment``'s namespace while this process lives (for ``nsenter --net=``)."""
        if segment == 'link':
            return f'/proc/{os.getpid()}/ns/net'
        return f'/proc/{os.getpid()}/fd/{self._fds[segment]}'

    # -- take down -------------------------------------------------------------------------------
    def close(self) -> None:
        """Stop the discovery server, delete the veth pairs, release the namespaces and restore
        this process's discovery settings.  Safe to call again, and after a failed :meth:`open`.
        Call it after the node processes have ended (they hold their namespaces too)."""
        self._stop_server()
        self._stop_bridge()
        if self._profile_dir is not None:
            self._profile_dir, profile_dir = None, self._profile_dir
            profile_dir.cleanup()
        ip = shutil.which('ip')
        while self._veths:
            iface = self._veths.pop()
            if ip is not None:
                subprocess.run([ip, 'link', 'del', iface], capture_output=True)
        while self._fds:
            _, fd = self._fds.popitem()
            os.close(fd)
        self._restore_this_process()


# -- real hosts ------------------------------------------------------------------------------------

class HostSegment(_Segments):
    """One machine's share of a run over real hosts (``--hosts space|ground|link``): the roles of
    segment ``here`` run on this machine, in its network; the other segments are started on
    theirs with the same scenario, ``--secrets`` directory and discovery.

    On ``link`` the orchestrator runs here with the network node (and, with a plain
    ``--discovery server``, the discovery server); ``space`` and ``ground`` start only their
    nodes (:func:`run_segment`).  The path between the segments is then the machines' network:
    give the link host an interface on each side and the two sides no route to each other.
    """

    def __init__(self, roles, topics, here: str, discovery: str = 'multicast', addresses: tuple[str, ...] = ()):
        if here not in SEGMENTS:
            raise HostsError(f'--hosts must name a segment ({", ".join(SEGMENTS)}), got {here!r}')
        super().__init__(roles, topics, discovery, addresses)
        self.here = self.label = here

    def local_roles(self, roles) -> list[str]:
        return [r for r in roles if self.segment_of.get(r) == self.here]

    def open(self) -> None:
        self._configure_this_process()

    def close(self) -> None:
        self._stop_server()
        self._restore_this_process()


#: The files of a ``--secrets`` directory shared by the hosts of one run.
SECRET_FILE, NONCE_FILE, KEY_FILE = 'run.secret', 'run_nonce', 'link_keys.json'


def write_shared_secrets(directory) -> Path:
    """Create ``directory`` (mode 0700) with a fresh run secret, run nonce and link key file (each
    0600), for the hosts of one run to share (copy it to the others, e.g. ``scp -r``).  Refuses an
    existing directory: the link's run nonce must never be used twice with the same keys."""
    from spacecraft_nodes.core.sdls import create_key_file, new_run_nonce
    from spacecraft_nodes.graph.trust import create_secret_file

    directory = Path(directory)
    try:
        directory.mkdir(mode=0o700, parents=False)
    except FileExistsError:
        raise HostsError(f'--secrets {directory} exists already: give every run a new directory '
                         f'(its run nonce must never repeat)') from None
    except OSError as exc:
        raise HostsError(f'--secrets {directory}: cannot create it ({exc.strerror})') from None
    create_secret_file(directory / SECRET_FILE)
    fd = os.open(directory / NONCE_FILE, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, 'w') as fh:
        fh.write(new_run_nonce().hex() + '\n')
    create_key_file(directory / KEY_FILE)
    return directory


def load_shared_secrets(directory, key_file: str | None = None):
    """The :class:`~spacecraft_nodes.run.run_secrets.RunSecrets` of a ``--secrets`` directory
    (``key_file``: the scenario's ``link.security.key_file``, if it names one); the run leaves the
    directory in place when it ends."""
    from spacecraft_nodes.run.run_secrets import RunSecrets

    directory = Path(directory)
    missing = [n for n in (SECRET_FILE, NONCE_FILE, KEY_FILE) if not (directory / n).is_file()]
    if missing:
        raise HostsError(f'--secrets {directory}: no {", ".join(missing)} there; copy the directory '
                         f'the link host\'s `spacecraft run --hosts link` wrote')

    class SharedRunSecrets(RunSecrets):
        def remove(self) -> None:      # the hosts share it: the user removes it after the run
            pass

    nonce = (directory / NONCE_FILE).read_text().strip()
    return SharedRunSecrets(directory, directory / SECRET_FILE,
                            Path(key_file).resolve() if key_file else directory / KEY_FILE, nonce)


def from_arguments(scenario, args):
    """The segments ``spacecraft run``'s ``--hosts``, ``--discovery``, ``--secrets``,
    ``--packet-loss`` and ``--packet-delay-ms`` ask for: ``None`` (one host), a
    :class:`SplitHosts` or a :class:`HostSegment`.  Bad input raises :class:`HostsError` or
    ``ValueError`` with one line."""
    from spacecraft_nodes.run.l2_bridge import PacketLink

    if args.hosts != 'split' and (args.packet_loss or args.packet_delay_ms):
        raise ValueError('--packet-loss and --packet-delay-ms act on the veth pairs of --hosts split only')
    if args.hosts == 'single':
        if args.discovery or args.secrets:
            raise ValueError('--discovery and --secrets configure the segments of --hosts only')
        return None
    if args.expose or args.in_process:
        raise ValueError(f'--hosts {args.hosts} runs the segments apart: it cannot be combined '
                         f'with --expose or --in-process')
    mode, addresses = parse_discovery(args.discovery, args.hosts)
    if args.hosts == 'split':
        return SplitHosts.for_scenario(scenario, mode, PacketLink(args.packet_loss, args.packet_delay_ms),
                                       scenario.seed)
    if not args.secrets:
        raise ValueError(f'--hosts {args.hosts} needs --secrets DIR (written by --hosts link, copied to '
                         f'the other hosts)')
    return HostSegment.for_scenario(scenario, args.hosts, mode, addresses)


def shared_secrets(scenario, args, log):
    """Real hosts: ``--hosts link`` writes the ``--secrets`` directory (and says so with ``log``),
    the other segments read it; ``None`` for one host or a split run (fresh secrets)."""
    if args.hosts not in ('space', 'ground', 'link'):
        return None
    if args.hosts == 'link':
        write_shared_secrets(args.secrets)
        log(f'[spacecraft] the run\'s secrets are in {args.secrets}: copy the directory to the other '
            f'hosts (e.g. scp -r) and start their segments; waiting for them')
    return load_shared_secrets(args.secrets, scenario.link.security.key_file or None)


def run_segment(scenario, segment: HostSegment, secrets, log_dir: Path, log) -> int:
    """Start the node processes of ``segment`` (space or ground) with ``scenario``'s parameters
    and keep them running until Ctrl-C, SIGTERM or SIGHUP (exit 130, 143, 129) or until one of
    them exits (exit 1).  Their output goes to ``log_dir/<role>.log``."""
    import tempfile

    from spacecraft_nodes.graph.trust import RUN_SECRET_ENV
    from spacecraft_nodes.run.orchestrator import (EXIT_INTERRUPTED, _Processes, _role_parameters, _stop_signals,
                                                   graph_environment)

    roles = [r for r in segment.segment_of if r not in ('sim_driver', 'recorder')]
    mine = segment.local_roles(roles)
    params = _role_parameters(scenario, roles, secrets if scenario.link.security.enabled else None, segment)
    env = {**graph_environment(), RUN_SECRET_ENV: str(secrets.secret_file)}
    received: list[int] = []
    with _stop_signals(received), tempfile.TemporaryDirectory(prefix='spacecraft_segment_') as work:
        procs = _Processes(mine, params, Path(work), log_dir, env, segment)
        log(f'[spacecraft] {segment.here} segment: {", ".join(mine)} running (discovery '
            f'{segment.discovery}{"=" + ",".join(segment.addresses) if segment.addresses else ""}); '
            f'Ctrl-C ends it')
        try:
            while not received and not procs.dead():
                time.sleep(0.1)
        finally:
            procs.stop()
    dead = procs.dead()
    if received:
        return EXIT_INTERRUPTED[received[0]]
    role, code = dead[0]
    log(f'[spacecraft] node {role!r} exited with code {code}; its last output:\n{procs.tail(role)}')
    return 1
