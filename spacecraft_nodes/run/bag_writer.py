"""One tick's messages into a rosbags MCAP bag in one call: the bytes that ``Writer.write`` writes.

The recorder writes each tick's messages at one log time.  ``rosbags.rosbag2.Writer.write`` costs
a dozen Python calls and a ``BytesIO`` per message, the largest part of an in-process graph's tick
after its own callbacks.  :func:`write_messages` appends the same MCAP Message records (opcode
0x05: channel id, sequence 0, log time, publish time, data) to the writer's open chunk with one
``struct`` pack each, and keeps the writer's and its storage's books (message index, chunk and bag
time range, per-channel counts) as ``write`` does, ending a chunk at the same size (1 MiB).  The
bag is the same, byte for byte; rosbags still writes everything else (schemas, channels, chunks'
indexes, summary, ``metadata.yaml``).

It relies on the internals of the pinned rosbags (``requirements.txt``), as the recorder's
:meth:`~spacecraft_nodes.run.recorder.Recorder.sync` does: :func:`supports` says whether a writer
has them, and a writer that does not is written by ``Writer.write``.
"""
from __future__ import annotations

import struct

from rosbags.rosbag2.enums import CompressionMode
from rosbags.rosbag2.storage_mcap import McapWriter

__all__ = ['supports', 'write_messages']

#: opcode, record length, channel id, sequence, log time, publish time (MCAP Message, little-endian)
_MESSAGE_HEAD = struct.Struct('<BQHIQQ')
_MESSAGE_FIELDS_BYTES = _MESSAGE_HEAD.size - 9     # the record length counts what follows it
_MESSAGE_OPCODE = 0x05
#: a chunk this large is ended after the message that made it so (``McapWriter.write``)
_CHUNK_BYTES = 2 ** 20


def supports(writer) -> bool:
    """Whether ``writer`` (an open ``rosbags.rosbag2.Writer``) is one :func:`write_messages` can
    write: MCAP storage, and no per-message compression."""
    return isinstance(writer.storage, McapWriter) and writer.compression_mode != CompressionMode.MESSAGE


def write_messages(writer, t_ns: int, messages) -> None:
    """Write ``messages`` ((connection, serialised data) pairs, in order) at log time ``t_ns``, as
    ``writer.write(connection, t_ns, data)`` for each would."""
    storage = writer.storage
    pack = _MESSAGE_HEAD.pack
    counts, channel_stats = writer.counts, storage.channel_stats
    n = 0
    chunk = None
    for connection, data in messages:
        if chunk is not storage.chunk:   # the first message, or a chunk was ended
            chunk = storage.chunk
            bio, index = chunk.bio, chunk.msgs
            chunk.message_start_time = min(t_ns, chunk.message_start_time)
            chunk.message_end_time = max(t_ns, chunk.message_end_time)
        cid = connection.id
        index[cid].append((t_ns, bio.tell()))
        bio.write(pack(_MESSAGE_OPCODE, _MESSAGE_FIELDS_BYTES + len(data), cid, 0, t_ns, t_ns))
        bio.write(data)
        channel_stats[cid] += 1
        counts[cid] += 1
        n += 1
        if bio.tell() > _CHUNK_BYTES:
            storage.close_chunk()
    if n:
        storage.message_start_time = min(t_ns, storage.message_start_time)
        storage.message_end_time = max(t_ns, storage.message_end_time)
        writer.min_timestamp = min(t_ns, writer.min_timestamp)
        writer.max_timestamp = max(t_ns, writer.max_timestamp)
