"""The userspace layer-2 bridge of ``--hosts split --packet-loss/--packet-delay-ms``: its frame
handling, and a split run over a lossy packet link that records the single-host run's bag."""
from __future__ import annotations

import re
import struct
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from spacecraft_nodes.core.rng import stream
from spacecraft_nodes.run.hosts import LOSSY_LINK_HEARTBEAT_S, _shipped_profile, lossy_link_profile
from spacecraft_nodes.run.l2_bridge import Direction, PacketLink, clear_udp_checksum


def _frame(proto=17, flags_fragment=0, checksum=0xBEEF, ihl=5):
    eth = b'\x02' * 6 + b'\x04' * 6 + b'\x08\x00'
    ip = struct.pack('!BBHHHBBH4s4s', 0x40 | ihl, 0, 20 + 8 + 4, 1, flags_fragment, 64, proto, 0,
                     bytes([10, 200, 1, 2]), bytes([10, 200, 1, 1])) + b'\x00' * (4 * (ihl - 5))
    udp = struct.pack('!HHHH', 7400, 7410, 12, checksum)
    return eth + ip + udp + b'data'


def test_the_udp_checksum_of_an_unfragmented_datagram_becomes_none():
    out = clear_udp_checksum(_frame())
    assert out[14 + 20 + 6:14 + 20 + 8] == b'\x00\x00'
    assert out[:40] == _frame()[:40] and out[42:] == _frame()[42:]           # nothing else changed
    with_options = clear_udp_checksum(_frame(ihl=6))
    assert with_options[14 + 24 + 6:14 + 24 + 8] == b'\x00\x00'


@pytest.mark.parametrize('frame', [_frame(flags_fragment=0x2000), _frame(flags_fragment=0x0010), _frame(proto=6),
                                   b'\xff' * 60, b'short'])
def test_fragments_other_protocols_and_short_frames_pass_unchanged(frame):
    assert clear_udp_checksum(frame) == frame


def test_frames_are_lost_at_the_configured_rate_with_the_seed_s_draws():
    n, p = 20_000, 0.2
    d = Direction(PacketLink(p, 0.0), stream(4, 'hosts/l2_bridge/space0b'))
    for i in range(n):
        d.offer(bytes([i % 256]), 0.0)
    # binomial: sd = sqrt(p (1 - p) / n) = 0.0028; 5 sd
    assert abs(d.dropped / n - p) < 5 * np.sqrt(p * (1 - p) / n)
    assert d.dropped + len(d.due(0.0)) == n
    again = Direction(PacketLink(p, 0.0), stream(4, 'hosts/l2_bridge/space0b'))
    for i in range(n):
        again.offer(bytes([i % 256]), 0.0)
    assert again.dropped == d.dropped                                       # the same draws


def test_frames_are_held_for_the_delay_in_their_order():
    d = Direction(PacketLink(0.0, 20.0), stream(0, 'x'))
    for k in range(3):
        d.offer(bytes([k]), 1.0 + 0.001 * k)
    assert d.due(1.0199) == []
    assert d.due(1.0205) == [b'\x00']
    assert d.due(5.0) == [b'\x01', b'\x02']


@pytest.mark.parametrize('kwargs, message', [
    ({'loss_probability': 1.0}, r'--packet-loss must be in \[0, 1\), got 1.0'),
    ({'loss_probability': -0.1}, r'--packet-loss must be in \[0, 1\)'),
    ({'delay_ms': 1e5}, '--packet-delay-ms must be between 0 and 10000'),
])
def test_a_bad_packet_link_is_one_line(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PacketLink(**kwargs)


def test_the_lossy_link_profile_adds_a_fast_heartbeat_to_the_shipped_profile(tmp_path):
    out = lossy_link_profile(_shipped_profile(), tmp_path / 'p.xml')
    ns = {'d': 'http://www.eprosima.com'}
    root = ET.parse(out).getroot()
    assert root.find('d:profiles/d:participant', ns).get('profile_name') == 'spacecraft_nodes_participant'
    writer = root.find('d:profiles/d:data_writer', ns)
    assert writer.get('is_default_profile') == 'true'
    period = writer.find('d:times/d:heartbeat_period', ns)
    assert int(period.find('d:sec', ns).text) + int(period.find('d:nanosec', ns).text) * 1e-9 == LOSSY_LINK_HEARTBEAT_S
    # a file that already has a default writer keeps it
    again = lossy_link_profile(out, tmp_path / 'q.xml')
    assert len(ET.parse(again).getroot().findall('d:profiles/d:data_writer', ns)) == 1


def test_a_split_run_over_a_lossy_packet_link_records_the_single_host_bag(tmp_path):
    import subprocess
    import sys

    from tests.graph_process import GraphProcess
    from tests.run.test_hosts import _CAN_SPLIT, _host_view, _same_bag, _single

    out = subprocess.run([sys.executable, '-c', _CAN_SPLIT], capture_output=True, text=True).stdout.strip()
    if out != 'ok':
        pytest.skip(f'--hosts split needs network namespaces, not available here: {out}')
    before = _host_view()
    split = GraphProcess('run', 'step_response', '--set', 'duration_s=8', '--hosts', 'split',
                         '--packet-loss', '0.05', '--packet-delay-ms', '2', '--bag', str(tmp_path / 'split'))
    assert split.finish(300) == 0, split.stderr
    counts = re.search(r'packet link \(forwarded, dropped frames per bridge port\): (.*)', split.stderr).group(1)
    ports = dict(re.findall(r'(\w+) (\d+/\d+)', counts))
    assert sorted(ports) == ['ground0b', 'ground0p', 'space0b', 'space0p']
    for fwd_drop in ports.values():
        forwarded, dropped = map(int, fwd_drop.split('/'))
        assert forwarded > 100 and dropped > 0
    print(_same_bag(_single(tmp_path, 'single', 'step_response', ['duration_s=8']), tmp_path / 'split'))
    assert _host_view() == before
