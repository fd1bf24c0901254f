"""Where a part's events go: the recorder's sinks, or, while deferred, held per agent.

The radio reads some senders' tables early, before beacons that come first in the order one
event per beacon gives; what those readings learn must be logged when each sender's own beacon
goes, so that the log is in that order. ``EventSink.deferred`` holds the events of such a block
by agent; ``release`` logs one agent's, in the order they came.
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import contextmanager

__all__ = ["EventSink", "one_by_one"]


def one_by_one(event: Callable) -> Callable:
    """An ``events(kind, rows)`` sink that gives each row to ``event`` (t, agent, kind, x, y,
    jam x, jam y, peer, hops, latency_s, waypoint: the recorder's row)."""

    def events(kind: str, rows: list[tuple]) -> None:
        for t, i, _, x, y, jx, jy, *rest in rows:
            kw = {k: v for k, v in zip(("peer", "hops", "latency_s", "waypoint"), rest) if v is not None}
            event(t, i, kind, x, y, **({} if jx is None else {"jam": (jx, jy)}), **kw)

    return events


class EventSink:
    """``event(t, agent, kind, ...)`` and ``events(kind, rows)`` into the recorder, or held."""

    def __init__(self, event: Callable, events: Callable | None = None):
        self._event = event
        self._events = events or one_by_one(event)
        self._held: dict[int, list] | None = None

    def event(self, t, i, *a, **k) -> None:
        if self._held is None:
            self._event(t, i, *a, **k)
        else:
            self._held.setdefault(i, []).append((self._event, (t, i, *a), k))

    def events(self, kind: str, rows: list[tuple]) -> None:
        if self._held is None:
            self._events(kind, rows)
        else:
            for r in rows:  # each row held under its own agent (r[1])
                self._held.setdefault(r[1], []).append((self._events, (kind, [r]), {}))

    @contextmanager
    def deferred(self, held: dict[int, list]):
        """Within the block, events go into ``held`` by agent instead of the recorder."""
        self._held = held
        try:
            yield
        finally:
            self._held = None

    @staticmethod
    def release(held: dict[int, list], i: int) -> None:
        """Log agent i's held events, in the order they came."""
        for log, a, k in held.pop(i):
            log(*a, **k)
