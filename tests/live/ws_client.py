"""A minimal client of the Foxglove WebSocket protocol (``foxglove.sdk.v1``, the successor of ``foxglove.websocket.v1`` with the same frames) for the tests.

Written from the protocol's specification, independently of the server under test: the server
sends JSON text frames (``serverInfo``, ``advertise``, ...) and binary data frames
``0x01 | subscription id (u32 LE) | log time (u64 LE, ns) | payload``; a client subscribes with
``{"op": "subscribe", "subscriptions": [{"id", "channelId"}]}``.
"""
from __future__ import annotations

import json
import re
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
            subscribed: dict[str, int] = {}   # topic -> the channel id its subscription is on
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
                        for topic in [t for t, cid in subscribed.items() if cid in gone]:
                            del subscribed[topic]
                    elif op == 'status':
                        said.append(str(msg.get('message')))
                        # foxglove-sdk sends an advertise before it files the channels it names, so
                        # a subscription that arrives in between is refused: subscribe again
                        refused = re.fullmatch(r'Unknown channel ID: (\d+)', str(msg.get('message')))
                        if refused:
                            for topic in [t for t, cid in subscribed.items() if cid == int(refused.group(1))]:
                                del subscribed[topic]
                    # (re)subscribe each wanted topic on its current channel: a topic advertised
                    # again under a new id before its old channel is unadvertised moves too
                    stale = [t for t in topics if t in channels and subscribed.get(t) != channels[t]['id']]
                    if all(t in channels for t in topics) and stale:
                        subs = []
                        for t in stale:
                            subs.append({'id': next_id, 'channelId': channels[t]['id']})
                            by_sub[next_id] = t
                            subscribed[t] = channels[t]['id']
                            next_id += 1
                        await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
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
