"""The data of a recorded bag, message for message, for the tests that compare two runs.

The nodes' log lines on ``/rosout`` carry wall-clock stamps and differ between two runs of one
seed, so they are left out; every other topic is compared as recorded (log time, raw CDR octets).
"""
from __future__ import annotations

from spacecraft_nodes.run.recorder import ROSOUT


def data_messages(path) -> list[tuple[str, int, bytes]]:
    """Every data message of the bag at ``path``: (topic, log time in ns, raw CDR octets)."""
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages() if c.topic != ROSOUT]


def data_messages_by_topic(path) -> dict[str, list[tuple[int, bytes]]]:
    """:func:`data_messages` grouped per topic: topic -> [(log time, raw octets)]."""
    out: dict = {}
    for topic, t, raw in data_messages(path):
        out.setdefault(topic, []).append((t, raw))
    return out
