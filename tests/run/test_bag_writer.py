"""The recorder's batched MCAP writing (spacecraft_nodes/run/bag_writer.py) writes the bag that
rosbags' own ``Writer.write`` writes, byte for byte."""
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import get_typestore

from spacecraft_nodes.run import bag_writer
from spacecraft_nodes.run.recorder import TYPESTORE


def _ticks(seed: int, n_ticks: int):
    """Ticks of (topic index, payload) messages: 0 to 5 messages a tick, of 0 to 4 kB each,
    enough in all to end the 1 MiB chunk several times."""
    rng = np.random.default_rng(seed)
    for tick in range(n_ticks):
        yield tick * 100_000_000, [(int(rng.integers(3)), rng.bytes(int(rng.integers(0, 4000))))
                                   for _ in range(int(rng.integers(0, 6)))]


def _write_bag(path: Path, batched: bool, ticks, compression=CompressionMode.NONE):
    """Write ``ticks`` to a bag at ``path``; return the closed writer and its chunks' count."""
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    if compression != CompressionMode.NONE:
        writer.set_compression(compression, CompressionFormat.ZSTD)
    writer.set_custom_data('scenario', 'test')
    typestore = get_typestore(TYPESTORE)
    writer.open()
    connections = [writer.add_connection(f'/topic{i}', 'std_msgs/msg/UInt8MultiArray', typestore=typestore)
                   for i in range(3)]
    for t_ns, messages in ticks:
        pairs = [(connections[i], data) for i, data in messages]
        if batched:
            assert bag_writer.supports(writer)
            bag_writer.write_messages(writer, t_ns, pairs)
        else:
            for connection, data in pairs:
                writer.write(connection, t_ns, data)
        if t_ns % 50_000_000_000 == 0:          # a chunk ended early, as the recorder's sync does
            if writer.storage.chunk.bio.tell():
                writer.storage.close_chunk()
    n_chunks = len(writer.storage.chunks)
    writer.close()
    return writer, n_chunks


def _same_bags(plain: Path, batch: Path) -> None:
    """The two bags' files are the same but for the bag's name (``plain``, ``batch``)."""
    for name in ('plain.mcap', 'metadata.yaml'):
        a = (plain / name).read_bytes()
        b = (batch / name.replace('plain', 'batch')).read_bytes()
        assert a.replace(b'plain', b'batch') == b, name


@pytest.mark.parametrize('compression', [CompressionMode.NONE, CompressionMode.STORAGE])
def test_batched_writing_gives_the_bag_writer_write_gives(tmp_path, compression):
    ticks = list(_ticks(seed=3, n_ticks=2000))
    assert sum(len(d) for _, m in ticks for _, d in m) > 8 * 2 ** 20   # chunks end on size, too
    plain, n_chunks = _write_bag(tmp_path / 'plain', False, ticks, compression)
    batched, _ = _write_bag(tmp_path / 'batch', True, ticks, compression)
    assert n_chunks >= 4 + 8    # 4 ended early, 8 or more on size
    _same_bags(tmp_path / 'plain', tmp_path / 'batch')
    assert batched.counts == plain.counts and sum(plain.counts.values()) > 1000


def test_an_empty_tick_changes_nothing(tmp_path):
    ticks = [(0, [(0, b'a')]), (100, []), (200, [(1, b'bc')])]
    plain, _ = _write_bag(tmp_path / 'plain', False, ticks)
    batched, _ = _write_bag(tmp_path / 'batch', True, ticks)
    assert (batched.min_timestamp, batched.max_timestamp) == (plain.min_timestamp, plain.max_timestamp) == (0, 200)
    _same_bags(tmp_path / 'plain', tmp_path / 'batch')


def test_per_message_compression_is_left_to_the_writer(tmp_path):
    writer = Writer(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.MESSAGE, CompressionFormat.ZSTD)
    writer.open()
    assert not bag_writer.supports(writer)
    writer.close()
