"""A minimal client of the Foxglove WebSocket protocol (``foxglove.sdk.v1``, the successor of ``foxglove.websocket.v1`` with the same frames) for the tests.

Written from the protocol's specification, independently of the server under test: the server
sends JSON text frames (``serverInfo``, ``advertise``, ...) and binary data frames
``0x01 | subscription id (u32 LE) | log time (u64 LE, ns) | payload``; a client subscribes with
``{"op": "subscribe", "subscriptions": [{"id", "channelId"}]}``.
"""
from __future__ import annotations

import json
import struct

SUBPROTOCOL = 'foxglove.sdk.v1'
MESSAGE_DATA = 0x01


def parse_data_frame(frame: bytes):
    """``(subscription id, log time ns, payload)`` of a binary message-data frame."""
    if not frame or frame[0] != MESSAGE_DATA:
        return None
    sub_id, log_ns = struct.unpack_from('<IQ', frame, 1)
    return sub_id, log_ns, frame[13:]


async def collect(url: str, topics: list[str], want: int, timeout_s: float = 60.0):
    """Connect, wait for ``topics`` to be advertised, subscribe, and return
    ``(channels by topic, {topic: [(log_ns, payload), ...]})`` once each topic has ``want`` messages."""
    import asyncio

    import websockets

    channels: dict[str, dict] = {}
    got = {t: [] for t in topics}
    by_sub: dict[int, str] = {}
    async with websockets.connect(url, subprotocols=[SUBPROTOCOL], max_size=None) as ws:
        async def run():
            subscribed = False
            async for frame in ws:
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg.get('op') == 'advertise':
                        for ch in msg['channels']:
                            channels[ch['topic']] = ch
                    if not subscribed and all(t in channels for t in topics):
                        subs = [{'id': i + 1, 'channelId': channels[t]['id']} for i, t in enumerate(topics)]
                        by_sub.update({s['id']: t for s, t in zip(subs, topics)})
                        await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
                        subscribed = True
                    continue
                parsed = parse_data_frame(frame)
                if parsed and parsed[0] in by_sub:
                    got[by_sub[parsed[0]]].append(parsed[1:])
                    if all(len(v) >= want for v in got.values()):
                        return
        await asyncio.wait_for(run(), timeout_s)
    return channels, got
