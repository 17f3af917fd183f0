"""Subcommands of the live view: ``spacecraft live`` and ``spacecraft demo {sse,encoding}``."""
from __future__ import annotations

__all__ = ['register']


def register(subparsers) -> None:
    from spacecraft_nodes.live import bridge, demo

    bridge.register(subparsers)
    demo.register(subparsers)
