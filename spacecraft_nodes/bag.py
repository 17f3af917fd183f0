"""Read a recorded run (rosbag2 directory, MCAP) into numpy arrays, topic by topic.

Each contract topic becomes a :class:`Series`: the sample stamps (``header.stamp``, s), the
bag's log times (s) and a 2-D array of values (one row per message) with column names, e.g.
``/plant/state_truth`` -> columns ``p q r phi theta psi``.  Analyses work on these arrays only.

A bag whose recording process was killed (SIGKILL, power cut) has an MCAP file without its
summary and no ``metadata.yaml``.  :func:`recover_bag` rebuilds a valid rosbag2 directory from the
chunks that reached the disk (read with the ``mcap`` library's stream reader, which stops cleanly at
the first incomplete record, and written again with the ``rosbags`` writer); :func:`read_bag` does
it by itself when it opens such a bag.  The damaged file is kept beside the rebuilt one.

The nodes' log lines (``/rosout``) are kept apart from the data: :attr:`RunData.logs` holds them
and :attr:`RunData.counts` counts only the data topics, which two runs of the same scenario and
seed record alike.

``spacecraft run`` names a bag ``bags/<scenario>-<YYYYmmdd-HHMMSS-ffffff>`` (:func:`default_bag_dir`,
microseconds, so runs repeated in the same second do not collide, and the names sort in time
order); :func:`resolve_bag` turns a scenario name into its newest bag there.

A run in a ROS namespace (``spacecraft run --namespace sc1``) records its topics under their names
in it (``/sc1/plant/measurement``; ``/rosout`` stays global).  :func:`read_bag` finds the namespace
from the bag's topics (:func:`bag_namespace`), or takes it, and keys every :class:`Series` by the
contract's name (``/plant/measurement``): the analyses read a namespaced bag as any other.
"""
from __future__ import annotations

import fcntl
import re
import shutil
import time
from dataclasses import dataclass, field
from operator import itemgetter
from pathlib import Path

import numpy as np
from spacecraft_nodes.errors import BagError
from spacecraft_nodes.yamlio import load_yaml

__all__ = ['Series', 'RunData', 'LogLine', 'read_bag', 'bag_topics', 'bag_messages', 'BagError', 'Recovery', 'needs_recovery',
           'recover_bag', 'being_recorded', 'bag_namespace', 'BAG_ROOT', 'default_bag_dir', 'bags_of', 'newest_bag', 'resolve_bag']

MCAP_MAGIC = b'\x89MCAP0\r\n'
#: where ``spacecraft run`` writes its bags by default (relative to the working directory)
BAG_ROOT = Path('bags')
_STAMP = re.compile(r'-(\d{8}-\d{6}(?:-\d{6}(?:-\d+)?)?)$')
#: rcl_interfaces/msg/Log levels by number
LOG_LEVELS = {10: 'DEBUG', 20: 'INFO', 30: 'WARN', 40: 'ERROR', 50: 'FATAL'}


def _safe_name(name: str) -> str:
    return re.sub(r'[^A-Za-z0-9_.+-]', '_', name)[:80].lstrip('.') or 'run'


def default_bag_dir(scenario_name: str, root: Path = BAG_ROOT, now: float | None = None) -> Path:
    """``root/<scenario>-<YYYYmmdd-HHMMSS-ffffff>`` (local time): unique for runs that start at
    least a microsecond apart; a name that exists anyway gets ``-2``, ``-3``, ..."""
    now = time.time() if now is None else now
    base = root / f'{_safe_name(scenario_name)}-{time.strftime("%Y%m%d-%H%M%S", time.localtime(now))}' \
        f'-{int(round((now % 1) * 1e6)) % 1000000:06d}'
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f'{base.name}-{n}')
    return path


def _mtime(path: Path) -> float:
    try:
        return path.stat().st_mtime
    except OSError:
        return float('-inf')        # not there: never the newest


def _age_key(path: Path):
    m = _STAMP.search(path.name)
    return (m.group(1) if m else '', _mtime(path), path.name)


def newest_bag(paths) -> Path:
    """The newest of several bag directories: by the time stamps in their names when they all
    have one (``spacecraft run``'s names), else by modification time."""
    paths = [Path(p) for p in paths]
    if len(paths) == 1:
        return paths[0]
    if all(_STAMP.search(p.name) for p in paths):
        return max(paths, key=_age_key)
    return max(paths, key=lambda p: (_mtime(p), p.name))


def bags_of(scenario_name: str, root: Path = BAG_ROOT) -> list[Path]:
    """The bag directories ``root/<scenario>-<stamp>`` of a scenario, oldest first (by the stamp in
    the name; the older ``-YYYYmmdd-HHMMSS`` names sort before the ones with microseconds of the
    same second)."""
    prefix = _safe_name(scenario_name) + '-'
    found = [item for item in (root.iterdir() if root.is_dir() else ())
             if item.name.startswith(prefix) and _STAMP.match(item.name[len(prefix) - 1:]) and item.is_dir()]
    return sorted(found, key=_age_key)


def resolve_bag(arg: str | Path, root: Path = BAG_ROOT) -> Path:
    """The bag an argument names: a path as it is, or a bare scenario name (no ``/``, not a
    directory here), whose newest bag under ``root`` it names (of those no run is still
    recording).  Raises :class:`BagError` for a name with no bag."""
    path = Path(arg)
    if path.is_dir() or '/' in str(arg):
        return path
    found = [b for b in bags_of(str(arg), root) if not being_recorded(b)]
    if found:
        return found[-1]
    raise BagError(f'{arg}: not a rosbag2 directory, and no bag of a scenario of that name in {root}/')


@dataclass
class Series:
    topic: str
    stamp_s: np.ndarray
    log_s: np.ndarray
    values: np.ndarray
    columns: tuple[str, ...]

    def column(self, name: str) -> np.ndarray:
        return self.values[:, self.columns.index(name)]

    def __len__(self) -> int:
        return len(self.stamp_s)


@dataclass
class RunData:
    path: Path
    series: dict = field(default_factory=dict)
    counts: dict = field(default_factory=dict)       # data topics only (module docstring)
    custom: dict = field(default_factory=dict)
    logs: list = field(default_factory=list)          # LogLine of every /rosout message
    namespace: str = '/'                              # the ROS namespace the run was recorded in
    # (stamp_s, [(name, level, message), ...]) of each /diagnostics message, by stamp (one stamp's
    # in recorded order), or None when read_bag was not asked for that topic
    diagnostics: list | None = None

    @property
    def scenario(self) -> dict:
        text = self.custom.get('spacecraft_nodes.scenario')
        return load_yaml(text) if text else {}

    def get(self, topic: str) -> Series | None:
        return self.series.get(topic)


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _row(msgtype: str, msg):
    """(stamp_s, values, columns) of one message, or None for types we do not tabulate."""
    if msgtype == 'sensor_msgs/msg/JointState':
        return _stamp(msg), list(msg.position), tuple(msg.name)
    if msgtype == 'geometry_msgs/msg/WrenchStamped':
        t = msg.wrench.torque
        return _stamp(msg), [t.x, t.y, t.z], ('tau_x', 'tau_y', 'tau_z')
    if msgtype == 'geometry_msgs/msg/Vector3Stamped':
        v = msg.vector
        return _stamp(msg), [v.x, v.y, v.z], ('x', 'y', 'z')
    if msgtype == 'rosgraph_msgs/msg/Clock':
        return msg.clock.sec + msg.clock.nanosec * 1e-9, [], ()
    if msgtype == 'std_msgs/msg/Float64MultiArray':
        labels = tuple(d.label for d in msg.layout.dim)
        return float('nan'), list(msg.data), labels
    return None


@dataclass(frozen=True)
class LogLine:
    """One recorded ``/rosout`` line: the tick's simulation time it was logged at (s), the level
    (``INFO``, ``WARN``, ...), the node's name and the text."""

    log_s: float
    level: str
    node: str
    text: str


@dataclass(frozen=True)
class Recovery:
    """What :func:`recover_bag` rebuilt: data messages kept (the ``/rosout`` lines are kept too, not
    counted), their last log time, the damaged file."""

    path: Path
    messages: int
    last_log_s: float
    damaged: Path

    def __str__(self) -> str:
        return (f'{self.path}: recovered {self.messages} messages up to t = {self.last_log_s:.3f} s '
                f'(the damaged file is kept as {self.damaged.name})')


def _mcap_file(path: Path) -> Path | None:
    files = sorted(path.glob('*.mcap'))
    return files[0] if len(files) == 1 else None


def being_recorded(path: str | Path) -> bool:
    """Is a running recorder still writing the bag at ``path``?  It holds a lock on the bag's
    pending custom-data file until it closes the bag; the OS drops the lock when the recording
    process dies, so a killed run's bag is not "being recorded"."""
    from spacecraft_nodes.run.recorder import PENDING_CUSTOM_DATA

    pending = Path(path) / PENDING_CUSTOM_DATA
    try:
        with open(pending, 'rb') as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_SH | fcntl.LOCK_NB)
            except BlockingIOError:
                return True
            fcntl.flock(fh, fcntl.LOCK_UN)
    except OSError:
        return False
    return False


def _refuse_if_recording(path: Path) -> None:
    if being_recorded(path):
        raise BagError(f'{path}: still being recorded by a running spacecraft run; read it when the run has ended')


def needs_recovery(path: str | Path) -> bool:
    """A bag directory whose recording never closed: no ``metadata.yaml``, or an MCAP file that
    does not end with the MCAP magic (truncated)."""
    path = Path(path)
    mcap = _mcap_file(path) if path.is_dir() else None
    if mcap is None:
        return False
    if not (path / 'metadata.yaml').is_file():
        return True
    size = mcap.stat().st_size
    if size < len(MCAP_MAGIC):
        return True
    with open(mcap, 'rb') as fh:
        fh.seek(size - len(MCAP_MAGIC))
        return fh.read() != MCAP_MAGIC


def _salvaged_records(mcap: Path):
    """(schemas, channels, messages) of every complete record of ``mcap``, in file order."""
    import struct

    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas, channels, messages = {}, {}, []
    with open(mcap, 'rb') as fh:
        try:
            for record in StreamReader(fh, record_size_limit=mcap.stat().st_size).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    messages.append(record)
        except (McapError, ValueError, EOFError, MemoryError, struct.error):
            pass  # the first incomplete or damaged record: everything before it is kept
    return schemas, channels, messages


def recover_bag(path: str | Path) -> Recovery:
    """Rebuild the bag directory ``path`` from what its recording wrote before it was killed.

    Every complete MCAP chunk is kept (the recorder ends one at least every
    :data:`~spacecraft_nodes.run.recorder.SYNC_PERIOD_S`); the custom data comes from the file the
    recorder wrote at open.  The rebuilt bag has the same name and layout as a closed one; the
    damaged MCAP file is kept in it as ``<name>.mcap.damaged`` and the node logs are kept too.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore

    from spacecraft_nodes.graph.contract import load_contract
    from spacecraft_nodes.run.recorder import PENDING_CUSTOM_DATA, ROSOUT, TYPESTORE, stamp_ros_distro

    path = Path(path)
    mcap = _mcap_file(path) if path.is_dir() else None
    if mcap is None:
        raise BagError(f'{path}: no MCAP file to recover')
    _refuse_if_recording(path)
    try:
        schemas, channels, messages = _salvaged_records(mcap)
        custom = {}
        pending = path / PENDING_CUSTOM_DATA
        if pending.is_file():
            custom = load_yaml(pending.read_text()) or {}
        elif (path / 'metadata.yaml').is_file():
            meta = load_yaml((path / 'metadata.yaml').read_text()) or {}
            custom = dict(meta.get('rosbag2_bagfile_information', {}).get('custom_data') or {})
        aside = path.with_name(path.name + '.recovering')
        if aside.exists():
            raise BagError(f'{path}: {aside} exists (an earlier recovery stopped); remove it first')
        path.rename(aside)
        typestore = get_typestore(TYPESTORE)
        contract = load_contract()
        writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        for key, value in custom.items():
            writer.set_custom_data(str(key), str(value))
        writer.open()
        conns = {}
        for cid, channel in sorted(channels.items()):
            msgtype = schemas[channel.schema_id].name if channel.schema_id in schemas else None
            if msgtype is None:
                continue
            spec = next((contract.topics[n] for n in contract.topics if channel.topic.endswith(n)), None)
            qos = [spec.qos.rosbags_qos()] if spec is not None else []
            conns[cid] = writer.add_connection(channel.topic, msgtype, typestore=typestore,
                                               offered_qos_profiles=qos)
        kept, last_ns = 0, 0
        for msg in messages:
            if msg.channel_id in conns:
                writer.write(conns[msg.channel_id], msg.log_time, msg.data)
                if channels[msg.channel_id].topic != ROSOUT:   # data messages, as RunData.counts
                    kept += 1
                last_ns = max(last_ns, msg.log_time)
        writer.close()
        stamp_ros_distro(path)
        damaged = path / f'{mcap.name}.damaged'
        (aside / mcap.name).rename(damaged)
        for item in aside.iterdir():
            if item.name not in ('metadata.yaml', PENDING_CUSTOM_DATA):
                item.rename(path / item.name)
        shutil.rmtree(aside)
    except OSError as exc:
        raise BagError(f'{path}: cannot recover the bag ({exc})') from None
    return Recovery(path, kept, last_ns * 1e-9, damaged)


def bag_namespace(topic_names, namespace: str | None = None) -> str:
    """The ROS namespace in which the bag with these topics was recorded: ``namespace`` if given
    (checked: some topic must be in it), else the one namespace whose names (contract names
    expanded by :func:`~spacecraft_nodes.graph.contract.resolve_name`) the bag's non-global topics
    are.  Raises :class:`BagError` when they are in several namespaces, or in none."""
    from spacecraft_nodes.graph.contract import ContractError, contract_name, load_contract, validate_namespace

    contract = load_contract()
    relative = [t for t in topic_names if not (t in contract.topics and contract.topics[t].absolute)]
    if namespace is not None:
        try:
            namespace = validate_namespace(namespace)
        except ContractError as exc:
            raise BagError(str(exc)) from None
        if relative and not any(contract_name(t, namespace, contract) for t in relative):
            raise BagError(f'no topic of namespace {namespace} in the bag (its topics: '
                           f'{", ".join(sorted(relative)[:4])}...)')
        return namespace
    found = set()
    for topic in relative:
        for name, spec in contract.topics.items():
            if not spec.absolute and (topic == name or topic.endswith(name)):
                ns = topic[:len(topic) - len(name)] or '/'
                if ns == '/' or contract_name(topic, ns, contract) == name:
                    found.add(ns)
                break
    if len(found) > 1:
        raise BagError(f'the bag holds the topics of several namespaces ({", ".join(sorted(found))}); '
                       f'name one (--namespace)')
    return found.pop() if found else '/'


def _bag_information(path: Path) -> dict:
    """The ``rosbag2_bagfile_information`` of the bag directory ``path``'s ``metadata.yaml``."""
    meta = load_yaml((path / 'metadata.yaml').read_text()) or {}
    return meta.get('rosbag2_bagfile_information') or {}


def bag_topics(info: dict) -> list[tuple[str, str, int]]:
    """``(topic, type, message count)`` of every topic of a bag, from its metadata ``info``
    (:func:`_bag_information`; rosbag2's ``topics_with_message_count``, topics without messages
    included)."""
    return [(t['topic_metadata']['name'], t['topic_metadata']['type'], int(t.get('message_count', 0)))
            for t in info.get('topics_with_message_count') or ()]


def bag_messages(path: str | Path, topics, info: dict | None = None):
    """``(topic, log time ns, CDR bytes)`` of every message on ``topics`` (full names) in the bag
    directory ``path``: in log-time order, ties in the order they were written (as rosbags'
    reader yields them), file after file of a split bag.

    Read from the MCAP files with the ``mcap`` library's indexed reader, chunk by chunk in file
    order, then sorted by log time (a stable sort: the order of ``mcap``'s and rosbags' own
    log-time iteration, whose per-message heap in Python took longer than reading).  rosbags'
    ``AnyReader`` would first parse the metadata's QoS strings with ruamel.yaml and every message
    definition in the bag: reading a ``step_response`` bag took 0.19 s that way, 0.08 s this
    (measured)."""
    from mcap.reader import make_reader

    path = Path(path)
    info = _bag_information(path) if info is None else info
    storage = info.get('storage_identifier')
    if storage != 'mcap':
        raise BagError(f'{path}: a {storage or "unknown"} bag: only MCAP bags are read (as spacecraft run writes them)')
    if info.get('compression_format'):
        raise BagError(f'{path}: its files are compressed ({info["compression_format"]}): not read here')
    wanted = list(topics)
    for name in info.get('relative_file_paths') or ():
        with open(path / name, 'rb') as fh:
            found = [(message.log_time, channel.topic, message.data) for _, channel, message
                     in make_reader(fh).iter_messages(topics=wanted, log_time_order=False)]
        found.sort(key=itemgetter(0))
        for log_ns, topic, raw in found:
            yield topic, log_ns, raw


def read_bag(path: str | Path, topics: list[str] | None = None, recover: bool = True,
             namespace: str | None = None) -> RunData:
    """Load the tabular topics of the bag at ``path`` (all, or only ``topics``, contract names).

    A bag whose recording was killed is first rebuilt with :func:`recover_bag` (``recover=True``).
    The topics of the run's namespace (``namespace``, or the bag's own, :func:`bag_namespace`) are
    keyed by their contract names; other namespaces' topics are left out.  The hot message types
    are read straight from their bytes (:data:`~spacecraft_nodes.graph.messages.READERS_BY_TYPE`,
    the fields :func:`_row` takes, as rosbags reads them), the others with rosbags' typestore.
    """
    from spacecraft_nodes.graph.contract import contract_name, load_contract

    from spacecraft_nodes.core.diagnostics import DIAGNOSTICS_TOPIC
    from spacecraft_nodes.graph.messages import READERS_BY_TYPE
    from spacecraft_nodes.run.recorder import ROSOUT, TYPESTORE

    path = Path(path)
    if needs_recovery(path):
        _refuse_if_recording(path)
        if recover:
            recover_bag(path)
    if not (path / 'metadata.yaml').is_file():
        raise BagError(f'{path}: not a rosbag2 directory (no metadata.yaml)')
    data = RunData(path)
    rows: dict[str, list] = {}
    try:
        info = _bag_information(path)
        data.custom = dict(info.get('custom_data') or {})
        bag = bag_topics(info)
        data.namespace = ns = bag_namespace([topic for topic, _, _ in bag], namespace)
        contract = load_contract()
        # contract name of each topic in the run's namespace (a topic the contract does not know
        # keeps its name when the run has none)
        named = {topic: contract_name(topic, ns, contract) or (topic if ns == '/' else None)
                 for topic, _, _ in bag}
        kept = {topic: msgtype for topic, msgtype, _ in bag
                if named[topic] is not None and (topics is None or named[topic] in topics)}
        for topic, _, count in bag:
            if topic in kept and named[topic] != ROSOUT:
                data.counts[named[topic]] = data.counts.get(named[topic], 0) + count
        if topics is None or DIAGNOSTICS_TOPIC in topics:
            data.diagnostics = []
        deserialize = None
        for topic, log_ns, raw in bag_messages(path, kept, info):
            msgtype = kept[topic]
            read = READERS_BY_TYPE.get(msgtype)
            if read is not None:
                msg = read(raw)
            else:
                if deserialize is None:
                    from rosbags.typesys import get_typestore

                    deserialize = get_typestore(TYPESTORE).deserialize_cdr
                msg = deserialize(raw, msgtype)
            name = named[topic]
            if name == DIAGNOSTICS_TOPIC:   # read here, not in a second pass
                data.diagnostics.append((_stamp(msg), [(st.name, int(st.level), st.message)
                                                       for st in msg.status]))
                continue
            if name == ROSOUT:
                data.logs.append(LogLine(log_ns * 1e-9, LOG_LEVELS.get(int(msg.level), str(msg.level)),
                                         msg.name, msg.msg))
                continue
            row = _row(msgtype, msg)
            if row is not None:
                rows.setdefault(name, []).append((row[0], log_ns * 1e-9, row[1], row[2]))
    except Exception as exc:  # the readers raise several errors; name the bag, keep one line
        if isinstance(exc, BagError):
            raise
        raise BagError(f'{path}: cannot read bag ({type(exc).__name__}: {exc})') from None
    if data.diagnostics:
        data.diagnostics.sort(key=lambda r: r[0])   # stable
    for topic, items in rows.items():
        columns = items[-1][3]
        width = max(len(r[2]) for r in items)
        values = np.full((len(items), width), np.nan)
        for i, r in enumerate(items):
            values[i, :len(r[2])] = r[2]
        data.series[topic] = Series(topic, np.array([r[0] for r in items]),
                                    np.array([r[1] for r in items]), values, columns)
    return data
