"""Read a recorded run (rosbag2 directory, MCAP) into numpy arrays, topic by topic.

Each contract topic becomes a :class:`Series`: the sample stamps (``header.stamp``, s), the
bag's log times (s) and a 2-D array of values (one row per message) with column names, e.g.
``/plant/state_truth`` -> columns ``p q r phi theta psi``.  Analyses work on these arrays only.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from spacecraft_nodes.errors import BagError

__all__ = ['Series', 'RunData', 'read_bag', 'BagError']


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
    counts: dict = field(default_factory=dict)
    custom: dict = field(default_factory=dict)

    @property
    def scenario(self) -> dict:
        text = self.custom.get('spacecraft_nodes.scenario')
        return yaml.safe_load(text) if text else {}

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


def read_bag(path: str | Path, topics: list[str] | None = None) -> RunData:
    """Load the tabular topics of the bag at ``path`` (all, or only ``topics``)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore

    from spacecraft_nodes.run.recorder import TYPESTORE

    path = Path(path)
    if not (path / 'metadata.yaml').is_file():
        raise BagError(f'{path}: not a rosbag2 directory (no metadata.yaml)')
    data = RunData(path)
    rows: dict[str, list] = {}
    try:
        meta = yaml.safe_load((path / 'metadata.yaml').read_text()) or {}
        data.custom = dict(meta.get('rosbag2_bagfile_information', {}).get('custom_data') or {})
        with AnyReader([path], default_typestore=get_typestore(TYPESTORE)) as reader:
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            for conn in conns:
                data.counts[conn.topic] = data.counts.get(conn.topic, 0) + conn.msgcount
            for conn, log_ns, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                row = _row(conn.msgtype, msg)
                if row is not None:
                    rows.setdefault(conn.topic, []).append((row[0], log_ns * 1e-9, row[1], row[2]))
    except Exception as exc:  # rosbags raises several reader errors; name the bag, keep one line
        if isinstance(exc, BagError):
            raise
        raise BagError(f'{path}: cannot read bag ({type(exc).__name__}: {exc})') from None
    for topic, items in rows.items():
        columns = items[-1][3]
        width = max(len(r[2]) for r in items)
        values = np.full((len(items), width), np.nan)
        for i, r in enumerate(items):
            values[i, :len(r[2])] = r[2]
        data.series[topic] = Series(topic, np.array([r[0] for r in items]),
                                    np.array([r[1] for r in items]), values, columns)
    return data
