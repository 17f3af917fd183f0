"""A userspace layer-2 bridge with packet loss and delay, for the veth pairs of ``--hosts split``.

The kernel here has no ``netem``, so ``spacecraft run --hosts split --packet-loss P
--packet-delay-ms D`` puts this bridge between each segment and the link namespace: the segment's
veth pair ends in a *bridge port* in the link namespace, the link's own interface in another, and
this process copies every Ethernet frame from one port to the other, dropping each with
probability ``P`` (i.i.d. Bernoulli) and holding the others ``D`` ms (a fixed delay, order kept).
This is a packet-level link, beside the network node's sample-level one: DDS's reliable QoS
retransmits what a lost packet carried, so packet loss costs latency, not samples.

The loss draws come from the scenario's seed (stream ``hosts/l2_bridge/<port>``); which packets
they hit still depends on DDS's own timing (heartbeats, retransmissions), so two runs with the
same seed need not lose the same packets.

A frame the sender left to checksum offload (veth) carries an unfinished UDP checksum; the
bridge sets the UDP checksum of an unfragmented IPv4 datagram to zero ("none", RFC 768), which
the receiver accepts.  On SIGINT or SIGTERM the bridge prints its counts per port and exits 0.
"""
from __future__ import annotations

import argparse
import heapq
import json
import select
import signal
import socket
import struct
import sys
import time
from dataclasses import dataclass, field

__all__ = ['PacketLink', 'Direction', 'clear_udp_checksum', 'main']

_ETH_P_ALL = 0x0003
_ETH_IPV4 = b'\x08\x00'
_IPPROTO_UDP = 17
MAX_DELAY_MS = 10_000.0


@dataclass(frozen=True)
class PacketLink:
    """The packet-level link: loss probability per frame, fixed delay (ms)."""

    loss_probability: float = 0.0
    delay_ms: float = 0.0

    def __post_init__(self):
        if not 0.0 <= self.loss_probability < 1.0:
            raise ValueError(f'--packet-loss must be in [0, 1), got {self.loss_probability!r}')
        if not 0.0 <= self.delay_ms <= MAX_DELAY_MS:
            raise ValueError(f'--packet-delay-ms must be between 0 and {MAX_DELAY_MS:g}, got {self.delay_ms!r}')

    @property
    def active(self) -> bool:
        return self.loss_probability > 0.0 or self.delay_ms > 0.0


def clear_udp_checksum(frame: bytes) -> bytes:
    """``frame`` with the UDP checksum of an unfragmented IPv4 datagram set to 0 (module docstring)."""
    if len(frame) < 42 or frame[12:14] != _ETH_IPV4 or frame[23] != _IPPROTO_UDP:
        return frame
    if struct.unpack('!H', frame[20:22])[0] & 0x3FFF:      # MF flag or a fragment offset
        return frame
    at = 14 + (frame[14] & 0x0F) * 4 + 6
    return frame[:at] + b'\x00\x00' + frame[at + 2:]


@dataclass
class Direction:
    """Frames from one port to its partner: loss draws, the delay queue and the counts."""

    link: PacketLink
    rng: object                        # numpy Generator (core.rng.stream)
    queue: list = field(default_factory=list)
    forwarded: int = 0
    dropped: int = 0
    _order: int = 0

    def offer(self, frame: bytes, now_s: float) -> None:
        if self.link.loss_probability and self.rng.random() < self.link.loss_probability:
            self.dropped += 1
            return
        self._order += 1
        heapq.heappush(self.queue, (now_s + self.link.delay_ms / 1000.0, self._order, frame))

    def due(self, now_s: float) -> list[bytes]:
        out = []
        while self.queue and self.queue[0][0] <= now_s:
            out.append(heapq.heappop(self.queue)[2])
        return out


def _port(name: str) -> socket.socket:
    s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(_ETH_P_ALL))
    s.bind((name, 0))
    s.setblocking(False)
    return s


def run(pairs: list[tuple[str, str]], link: PacketLink, seed: int) -> dict:
    """Bridge each ``(a, b)`` pair of interfaces until SIGINT/SIGTERM; return the counts."""
    from spacecraft_nodes.core.rng import stream

    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(1))
    socks, partner, dirs = {}, {}, {}
    for a, b in pairs:
        sa, sb = _port(a), _port(b)
        socks[sa], socks[sb] = a, b
        partner[sa], partner[sb] = sb, sa
        dirs[sa] = Direction(link, stream(seed, f'hosts/l2_bridge/{a}'))
        dirs[sb] = Direction(link, stream(seed, f'hosts/l2_bridge/{b}'))
    print('l2_bridge: up', flush=True)
    while not stop:
        now = time.monotonic()
        nxt = min((d.queue[0][0] for d in dirs.values() if d.queue), default=now + 0.1)
        try:
            ready, _, _ = select.select(list(socks), [], [], max(0.0, min(nxt - now, 0.1)))
        except InterruptedError:
            continue
        now = time.monotonic()
        for s in ready:
            while True:
                try:
                    frame, addr = s.recvfrom(65535)
                except (BlockingIOError, InterruptedError):
                    break
                if addr[2] != socket.PACKET_OUTGOING:      # not the copies we send ourselves
                    dirs[s].offer(frame, now)
        for s, d in dirs.items():
            for frame in d.due(now):
                try:
                    partner[s].send(clear_udp_checksum(frame))
                    d.forwarded += 1
                except OSError:
                    d.dropped += 1
    return {socks[s]: {'forwarded': d.forwarded, 'dropped': d.dropped} for s, d in dirs.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='python -m spacecraft_nodes.run.l2_bridge', description=__doc__.splitlines()[0])
    ap.add_argument('--pair', action='append', required=True, metavar='A:B', help='two interfaces to bridge')
    ap.add_argument('--loss', type=float, default=0.0)
    ap.add_argument('--delay-ms', type=float, default=0.0)
    ap.add_argument('--seed', type=int, default=0)
    args = ap.parse_args(argv)
    counts = run([tuple(p.split(':', 1)) for p in args.pair], PacketLink(args.loss, args.delay_ms), args.seed)
    print('l2_bridge: ' + json.dumps(counts), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
