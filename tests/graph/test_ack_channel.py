"""The ack channel (graph/ack_channel.py): node acks over an inherited socket, parsed strictly."""
import json
import os
import socket
import struct
import subprocess
import sys
import threading
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spacecraft_nodes.graph.ack import MAX_ACK_OCTETS, Ack, AckError
from spacecraft_nodes.graph.ack_channel import (ACK_FD_ENV, RECORD_PIECE_OCTETS, RECORD_TOPICS_ENV,
                                                AckChannels, AckDecoder, AckSender, Record,
                                                record_topics_from_environment, sender_from_environment)


def _pair():
    return socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)


def _layout(pub, sub):
    return b'L' + json.dumps({'pub': pub, 'sub': sub}).encode()


def _counts(ready, *counts):
    return b'C' + bytes([ready]) + struct.pack(f'<{len(counts)}Q', *counts)


def test_sender_to_decoder_round_trip_sends_the_layout_once_and_again_when_it_changes():
    a, b = _pair()
    sender, decoder = AckSender(a), AckDecoder('plant')
    pub, sub = {'/plant/measurement': 3}, {'/clock': 3, '/plant/torque_cmd': 2}
    sender.send(True, pub, sub)
    sender.send(False, pub, sub)
    pub['/plant/truth'] = 1        # a new topic: a new layout first
    sender.send(True, pub, sub)
    frames = [b.recv(MAX_ACK_OCTETS + 1) for _ in range(5)]
    assert [f[:1] for f in frames] == [b'L', b'C', b'C', b'L', b'C']
    acks = [decoder.decode(f) for f in frames]
    assert acks[0] is None and acks[3] is None
    assert acks[1] == Ack('plant', True, {'/plant/measurement': 3}, {'/clock': 3, '/plant/torque_cmd': 2})
    assert acks[2].ready is False
    assert acks[4].pub == {'/plant/measurement': 3, '/plant/truth': 1}
    a.close(), b.close()


def test_a_sender_whose_driver_has_gone_drops_its_acks_and_keeps_running():
    a, b = _pair()
    b.close()
    sender = AckSender(a)
    sender.send(True, {'/a': 1}, {})
    sender.send(True, {'/a': 2}, {})
    assert sender.broken
    a.close()


@pytest.mark.parametrize('frames, reason', [
    ([b''], 'empty ack frame'),
    ([b'X'], 'unknown ack frame kind'),
    ([_counts(1, 1)], 'counts before any layout'),
    ([b'L{"pub": ['], 'not JSON'),
    ([b'L\xff\xfe'], 'not JSON'),
    ([b'L[1]'], 'exactly "pub" and "sub"'),
    ([b'L{"pub": [], "sub": [], "x": 1}'], 'exactly "pub" and "sub"'),
    ([_layout({'/a': 1}, [])], 'must be a list of topics'),
    ([_layout(['not a topic'], [])], 'not a topic name'),
    ([_layout([1], [])], 'not a topic name'),
    ([_layout(['/a', '/a'], [])], 'names a topic twice'),
    ([_layout([f'/t{i}' for i in range(200)], [])], 'lists 200 topics'),
    ([_layout(['/a'], ['/b']), _counts(1, 1)], 'the layout needs 18'),
    ([_layout(['/a'], []), _counts(2, 1)], '"ready" octet must be 0 or 1'),
    ([_layout(['/a'], []), _counts(1, 2 ** 53)], 'out of range'),
    ([b'L' + b' ' * MAX_ACK_OCTETS], 'oversized'),
    ([b'L' + b'[' * 5000 + b']' * 5000], 'not JSON'),     # deep nesting: RecursionError, caught
])
def test_hostile_frames_are_rejected_with_a_reason(frames, reason):
    decoder = AckDecoder('plant')
    *good, bad = frames
    for f in good:
        decoder.decode(f)
    with pytest.raises(AckError, match=reason):
        decoder.decode(bad)


@settings(max_examples=400, deadline=None)
@given(st.lists(st.one_of(st.binary(max_size=64),
                          st.binary(max_size=40).map(lambda b: b'C' + b),
                          st.binary(max_size=40).map(lambda b: b'R' + b),
                          st.lists(st.text(max_size=8), max_size=3).map(lambda n: _layout(n, n[:1]))),
                max_size=6))
def test_decoder_only_ever_raises_ack_error(frames):
    decoder = AckDecoder('plant')
    for f in [_layout(['/a'], ['/b']), *frames]:
        try:
            ack = decoder.decode(f)
        except AckError:
            continue
        if isinstance(ack, list):   # records
            assert all(isinstance(r, Record) and r.topic == '/a' for r in ack)
        elif ack is not None:
            assert ack.role == 'plant' and isinstance(ack.ready, bool)
            assert all(isinstance(v, int) and 0 <= v < 2 ** 53 for v in (*ack.pub.values(), *ack.sub.values()))


def test_sender_from_environment_takes_only_its_own_roles_socket_and_consumes_the_variable():
    a, b = _pair()
    env = {ACK_FD_ENV: f'network:{a.fileno()}'}
    assert sender_from_environment('plant', env) is None and ACK_FD_ENV in env   # the network's
    for bad in ('plant', 'plant:x', 'plant:', f'plant:{os.open(os.devnull, os.O_RDONLY)}'):
        assert sender_from_environment('plant', {ACK_FD_ENV: bad}) is None
    env = {ACK_FD_ENV: f'plant:{a.fileno()}'}
    sender = sender_from_environment('plant', env)
    assert sender is not None and ACK_FD_ENV not in env
    sender.send(True, {'/a': 1}, {})
    assert b.recv(100)[:1] == b'L'
    sender.close(), b.close()


def test_channels_carry_a_child_processes_acks_to_the_driver_in_order():
    """A real child inherits its end (pass_fds + the variable); the reader thread hands its acks,
    decoded and in order, to the consumer; a forged frame is an error line, not an ack."""
    channels = AckChannels()
    fd = channels.create('plant')
    child = ('import os, sys\n'
             'from spacecraft_nodes.graph.ack_channel import sender_from_environment\n'
             's = sender_from_environment("plant")\n'
             'for i in range(1, 201): s.send(True, {"/plant/measurement": i}, {"/clock": i})\n'
             's.sock.send(b"C\\x01")\n')
    woken, acks = threading.Event(), []
    channels.start(woken.set, lambda items, errors: acks.extend(items) or False)
    proc = subprocess.run([sys.executable, '-c', child], env={**os.environ, **channels.environment('plant')},
                          pass_fds=(fd,), timeout=60)
    channels.spawned('plant')
    assert proc.returncode == 0
    errors = []
    deadline = time.monotonic() + 60
    while (len(acks) < 200 or not errors) and time.monotonic() < deadline:
        woken.wait(0.1)
        woken.clear()
        errors += channels.drain()
    channels.close()
    assert [a.pub['/plant/measurement'] for a in acks] == list(range(1, 201))
    assert all(a.role == 'plant' and a.sub['/clock'] == a.pub['/plant/measurement'] for a in acks)
    assert len(errors) == 1 and 'ignored ack from plant' in errors[0]


def test_a_lost_wake_is_repeated_until_the_driver_drains():
    """The middleware can lose a guard-condition trigger (module docstring): a wake the consumer
    asked for is repeated, again and again, until the driver drains -- then the wakes stop."""
    from spacecraft_nodes.graph.ack_channel import REWAKE_S

    channels = AckChannels()
    fd = channels.create('plant')
    sender = AckSender(socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET, fileno=os.dup(fd)))
    channels.spawned('plant')   # as the orchestrator does once the child has its end
    wakes, acks = [], []
    # a consumer that asks for every batch, and a driver that never hears the wakes
    channels.start(lambda: wakes.append(time.monotonic()), lambda items, errors: acks.extend(items) or True)
    try:
        sender.send(True, {'/plant/measurement': 7}, {'/clock': 7})
        deadline = time.monotonic() + 60
        while len(wakes) < 4 and time.monotonic() < deadline:
            time.sleep(REWAKE_S)
        assert len(wakes) >= 4, 'an ack woke the driver only once'
        assert channels.drain() == [] and [a.pub for a in acks] == [{'/plant/measurement': 7}]
        settled = len(wakes)
        time.sleep(50 * REWAKE_S)
        assert len(wakes) <= settled + 1, 'the reader kept waking the driver with nothing queued'
    finally:
        sender.close()
        channels.close()


def test_a_consumer_takes_each_batch_in_the_reader_thread_and_wakes_the_driver_only_when_it_asks():
    """With ``take`` (the driver's), the reader hands over the decoded acks and records in arrival
    order, in its own thread, and wakes the driver only when ``take`` says so or a frame was
    refused."""

    channels = AckChannels()
    fd = channels.create('plant')
    sender = AckSender(socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET, fileno=os.dup(fd)))
    channels.spawned('plant')
    events, threads, done = [], set(), threading.Event()

    def take(items, errors):
        threads.add(threading.current_thread().name)
        for item in items:
            events.append(('record', item.messages[0]) if type(item) is Record else ('ack', item.pub['/m']))
        last = items[-1]
        if type(last) is not Record and last.pub['/m'] == 3:
            done.set()
            return True
        return False

    channels.start(lambda: events.append(('wake',)), take)
    try:
        for i in (1, 2, 3):
            sender.record('/m', (b'sample %d' % i,))
            sender.send(True, {'/m': i}, {'/clock': i})
        assert done.wait(60), events
        deadline = time.monotonic() + 60
        while ('wake',) not in events and time.monotonic() < deadline:
            time.sleep(0.001)
        errors = channels.drain()
        assert errors == []
        assert events[:7] == [('record', b'sample 1'), ('ack', 1), ('record', b'sample 2'), ('ack', 2),
                              ('record', b'sample 3'), ('ack', 3), ('wake',)], events
        assert threads == {'ack-channels'}
        sender.sock.send(b'C\x01')   # a count frame that does not match the layout: refused
        deadline = time.monotonic() + 60
        while not errors and time.monotonic() < deadline:
            time.sleep(0.001)
            errors += channels.drain()
        assert len(errors) == 1 and 'ignored ack from plant' in errors[0]
        assert events.count(('wake',)) >= 2
    finally:
        sender.close()
        channels.close()


def _drain_frames(sock, n):
    return [sock.recv(70000) for _ in range(n)]


def test_records_go_before_the_ack_that_counts_them_and_decode_to_the_published_bytes():
    a, b = _pair()
    sender, decoder = AckSender(a), AckDecoder('plant')
    pub, sub = {'/plant/measurement': 2, '/diagnostics': 1}, {'/clock': 1}
    sender.record('/plant/measurement', (b'\x00\x01\x00\x00first',))
    sender.record('/diagnostics', (b'', b'two', b'three'))   # (a frames message: several at once)
    sender.record('/plant/measurement', (b'second',))
    sender.send(True, pub, sub)
    sender.send(True, pub, sub)                              # nothing recorded since: counts only
    frames = _drain_frames(b, 3)
    # the records and the ack that counts them in one datagram (one wake of the driver)
    assert [f[:1] for f in frames] == [b'L', b'A', b'C']
    out = [decoder.decode(f) for f in frames]
    assert out[0] is None
    assert out[1] == [Record('plant', '/plant/measurement', [b'\x00\x01\x00\x00first']),
                      Record('plant', '/diagnostics', [b'', b'two', b'three']),
                      Record('plant', '/plant/measurement', [b'second']),
                      Ack('plant', True, pub, sub)]
    assert out[2] == Ack('plant', True, pub, sub)


def test_records_that_fill_a_frame_with_the_counts_go_apart_from_them():
    # the largest payload that fits beside the counts goes with them; one octet more, apart
    a, b = _pair()
    sender, decoder = AckSender(a), AckDecoder('plant')
    pub = {'/plant/measurement': 1}
    fits = RECORD_PIECE_OCTETS - 8 - 10                      # counts: one uint64; group + length: 10
    for size, kinds in ((fits, [b'L', b'A']), (fits + 1, [b'R', b'C'])):
        sender.record('/plant/measurement', (bytes(size),))
        sender.send(False, pub, {})
        frames = _drain_frames(b, len(kinds))
        assert [f[:1] for f in frames] == kinds
        assert all(len(f) <= 2 + RECORD_PIECE_OCTETS for f in frames)
        decoded = []
        for f in frames:
            out = decoder.decode(f)
            decoded += out if isinstance(out, list) else [] if out is None else [out]
        assert decoded == [Record('plant', '/plant/measurement', [bytes(size)]), Ack('plant', False, pub, {})]


@pytest.mark.parametrize('frame, reason', [
    (b'A', 'before any layout'),
    (b'A\x01' + struct.pack('<Q', 1), None),
    (b'A\x01' + struct.pack('<Q', 1) + b'\x05', 'group header'),
    (b'A\x01\x01', 'counts frame of'),
    (b'A\x02' + struct.pack('<Q', 1), 'ready'),
    (b'A\x01' + struct.pack('<Q', 1) + bytes(RECORD_PIECE_OCTETS), 'oversized records-and-counts'),
])
def test_a_malformed_records_and_counts_frame_is_refused_with_its_reason(frame, reason):
    decoder = AckDecoder('plant')
    if reason != 'before any layout':
        decoder.decode(_layout(['/plant/measurement'], []))
    if reason is None:   # counts with an empty payload: an ack and no records
        assert decoder.decode(frame) == [Ack('plant', True, {'/plant/measurement': 1}, {})]
        return
    with pytest.raises(AckError, match=reason):
        decoder.decode(frame)


def test_a_records_and_counts_frame_inside_a_pieced_payload_is_refused():
    decoder = AckDecoder('plant')
    decoder.decode(_layout(['/plant/measurement'], []))
    assert decoder.decode(b'R\x01' + bytes(4)) is None            # a piece, more to come
    with pytest.raises(AckError, match='incomplete'):
        decoder.decode(b'A\x01' + struct.pack('<Q', 1))
    # the channel goes on: the half payload is dropped, the next frame decodes
    assert decoder.decode(b'A\x01' + struct.pack('<Q', 2)) == [Ack('plant', True, {'/plant/measurement': 2}, {})]


def test_a_record_payload_larger_than_a_frame_goes_in_pieces_and_comes_back_whole():
    a, b = _pair()
    sender, decoder = AckSender(a), AckDecoder('network')
    big = bytes(range(256)) * (3 * RECORD_PIECE_OCTETS // 256 + 7)
    sender.record('/network/link_stats', (big, b'small'))
    # (sent from a thread: the pieces together overflow the socket's buffer until they are read)
    sending = threading.Thread(target=sender.send, args=(True, {'/network/link_stats': 2}, {}))
    sending.start()
    frames = _drain_frames(b, 6)
    sending.join(timeout=60)
    assert [f[:1] for f in frames] == [b'L', b'R', b'R', b'R', b'R', b'C']
    assert all(len(f) <= 2 + RECORD_PIECE_OCTETS for f in frames)
    out = [decoder.decode(f) for f in frames]
    assert out[:4] == [None] * 4      # the layout, then pieces with "more" set
    assert out[4] == [Record('network', '/network/link_stats', [big, b'small'])]
    assert out[5].pub == {'/network/link_stats': 2}


@pytest.mark.parametrize('frame, reason', [
    (b'R', 'more'),
    (b'R\x02', 'more'),
    (b'R\x00\x05', 'group header'),
    (b'R\x00' + struct.pack('<HI', 9, 1), 'topic index'),
    (b'R\x00' + struct.pack('<HI', 0, 1) + b'\x01', 'message length'),
    (b'R\x00' + struct.pack('<HI', 0, 1) + struct.pack('<I', 10) + b'short', 'inside a message'),
    (b'R\x00' + bytes(RECORD_PIECE_OCTETS + 1), 'oversized record frame'),
])
def test_a_malformed_record_frame_is_refused_with_its_reason(frame, reason):
    decoder = AckDecoder('plant')
    decoder.decode(_layout(['/plant/measurement'], []))
    with pytest.raises(AckError, match=reason):
        decoder.decode(frame)
    # the channel goes on: the next well-formed record decodes
    assert decoder.decode(b'R\x00' + struct.pack('<HI', 0, 1) + struct.pack('<I', 2) + b'ok') == \
        [Record('plant', '/plant/measurement', [b'ok'])]


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_any_record_frame_decodes_or_raises_only_ack_error(junk):
    decoder = AckDecoder('plant')
    decoder.decode(_layout(['/plant/measurement', '/diagnostics'], ['/clock']))
    for kind in (b'R', b'A'):
        try:
            out = decoder.decode(kind + junk)
        except AckError:
            continue
        if kind == b'R':
            assert out is None or all(isinstance(r, Record) for r in out)
        else:   # its records, then the ack
            assert all(isinstance(r, Record) for r in out[:-1]) and isinstance(out[-1], Ack)


def test_the_record_topics_come_from_the_environment_and_only_topic_names_count():
    assert record_topics_from_environment({RECORD_TOPICS_ENV: '/plant/measurement,,not a topic,/diagnostics'}) \
        == {'/plant/measurement', '/diagnostics'}
    assert record_topics_from_environment({}) == frozenset()
