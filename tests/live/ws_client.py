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
    ``(channels by topic, {topic: [(log_ns, payload), ...]})`` once each topic has ``want`` messages.

    An ``unadvertise`` drops its channels and the client subscribes again to what is advertised
    next, as a Foxglove app does; on timeout the error names what the server said (its ``status``
    messages) and how far the collection got."""
    import asyncio

    import websockets

    channels: dict[str, dict] = {}
    got = {t: [] for t in topics}
    by_sub: dict[int, str] = {}
    said: list[str] = []
    async with websockets.connect(url, subprotocols=[SUBPROTOCOL], max_size=None) as ws:
        async def run():
            subscribed: set[str] = set()
            next_id = 1
            async for frame in ws:
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    op = msg.get('op')
                    if op == 'advertise':
                        for ch in msg['channels']:
                            channels[ch['topic']] = ch
                    elif op == 'unadvertise':
                        gone = set(msg.get('channelIds', []))
                        for topic in [t for t, ch in channels.items() if ch['id'] in gone]:
                            del channels[topic]
                            subscribed.discard(topic)
                    elif op == 'status':
                        said.append(str(msg.get('message')))
                    if all(t in channels for t in topics) and subscribed != set(topics):
                        subs = []
                        for t in set(topics) - subscribed:
                            subs.append({'id': next_id, 'channelId': channels[t]['id']})
                            by_sub[next_id] = t
                            next_id += 1
                        await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
                        subscribed = set(topics)
                    continue
                parsed = parse_data_frame(frame)
                if parsed and parsed[0] in by_sub:
                    got[by_sub[parsed[0]]].append(parsed[1:])
                    if all(len(v) >= want for v in got.values()):
                        return
        try:
            await asyncio.wait_for(run(), timeout_s)
        except asyncio.TimeoutError:
            raise TimeoutError(f'no {want} messages on each of {topics} within {timeout_s} s: advertised '
                               f'{sorted(channels)}, received { {t: len(v) for t, v in got.items()} }, '
                               f'server said {said}') from None
    return channels, got
