"""The protocols of a des run (``protocols = [...]``, cosim.protocol): their instances, timers and
messages, and the provider each instance acts through.

One ``ProtocolHost`` per run holds an instance of every protocol for every agent. Its timers are
SimPy events (``Priority.RADIO``); a message goes to the radio (``send_message``: a frame of the
given size, kind ``message`` in packets.parquet, through the MAC and the channel like any other),
and each admitted copy arrives at its receiver's instance of the same protocol as a SimPy event
at its arrival time (a unicast one at its addressee only). A protocol reads what its agent
knows: its own position, its neighbour table (brought up to date first, as a control tick does),
the jam points it knows; ``learn_jam_point`` adds one to its knowledge, which the controller
steers by from its next tick. Rows it logs go to protocol.parquet.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from cosim.engines.des.scheduling import Priority, at_heap_time
from cosim.engines.des.tables import table_entries
from cosim.protocol import Beacon, Message, Neighbour, Protocol, Provider

__all__ = ["ProtocolHost", "Outgoing", "protocol_columns"]

#: pyarrow types of the column types a protocol may declare
_ARROW = {"float64": "float64", "int64": "int64", "bool": "bool_", "string": "string"}


class Outgoing:
    """A protocol message on its way: which protocol, what, how big, to whom."""

    __slots__ = ("k", "payload", "size_bytes", "dst", "t_sent")

    def __init__(self, k: int, payload, size_bytes: int, dst: int | None, t_sent: float):
        self.k, self.payload, self.size_bytes, self.dst, self.t_sent = k, payload, size_bytes, dst, t_sent


def protocol_columns(classes: list[type]) -> list[tuple[str, str]]:
    """The declared columns of protocol.parquet over every protocol, in order (name, type); a
    ValueError names a column two protocols declare with different types, or a type not allowed."""
    from cosim.protocol import COLUMN_TYPES

    out: dict[str, str] = {}
    for cls in classes:
        for name, typ in dict(getattr(cls, "columns", {}) or {}).items():
            if typ not in COLUMN_TYPES:
                raise ValueError(f"{cls.__name__}.columns['{name}'] = {typ!r}: a column is one of "
                                 f"{', '.join(COLUMN_TYPES)}")
            if name in ("t_s", "agent", "protocol"):
                raise ValueError(f"{cls.__name__}.columns: '{name}' is one of protocol.parquet's own columns")
            if out.setdefault(name, typ) != typ:
                raise ValueError(f"protocol.parquet column '{name}' is declared {out[name]} and {typ}")
    return list(out.items())


def protocol_schema(classes: list[type]):
    """protocol.parquet's schema: t_s, agent, protocol, then every declared column (nullable)."""
    import pyarrow as pa

    fields = [pa.field("t_s", pa.float64(), nullable=False), pa.field("agent", pa.int32(), nullable=False),
              pa.field("protocol", pa.dictionary(pa.int8(), pa.string()), nullable=False)]
    fields += [pa.field(n, getattr(pa, _ARROW[t])()) for n, t in protocol_columns(classes)]
    return pa.schema(fields)


class _AgentProvider(Provider):
    """What protocol ``k`` of agent ``i`` acts through (cosim.protocol.Provider)."""

    def __init__(self, host: ProtocolHost, k: int, i: int):
        self.host, self.k, self.agent = host, k, i

    @property
    def now(self) -> float:
        return float(self.host.env.now)

    def send(self, payload, size_bytes: int, dst: int | None = None) -> None:
        if not isinstance(size_bytes, int) or isinstance(size_bytes, bool) or not 1 <= size_bytes <= 100_000:
            raise ValueError(f"send: size_bytes is an int from 1 to 100000, not {size_bytes!r}")
        if dst is not None and not (isinstance(dst, int) and 0 <= dst < self.host.n and dst != self.agent):
            raise ValueError(f"send: dst is another agent's id (0 to {self.host.n - 1}) or None, not {dst!r}")
        self.host.send(self.agent, Outgoing(self.k, payload, size_bytes, dst, self.now))

    def schedule(self, delay_s: float, name: str = "") -> int:
        if not (isinstance(delay_s, (int, float)) and math.isfinite(delay_s) and delay_s >= 0):
            raise ValueError(f"schedule: delay_s is a finite number >= 0, not {delay_s!r}")
        return self.host.schedule(self.k, self.agent, float(delay_s), str(name))

    def cancel(self, handle: int) -> None:
        self.host.timers.pop(handle, None)

    def position(self) -> tuple[float, float]:
        q = self.host.motion.position(self.agent, self.now)
        return float(q[0]), float(q[1])

    def neighbours(self) -> list[Neighbour]:
        return self.host.neighbours(self.agent, self.now)

    def known_jam_points(self) -> list[tuple[float, float]]:
        return self.host.known_points(self.agent, self.now)

    def learn_jam_point(self, x_m: float, y_m: float, source: int | None = None) -> bool:
        return self.host.learn(self.agent, float(x_m), float(y_m), self.now, source)

    def log(self, **row) -> None:
        self.host.log(self.k, self.agent, self.now, row)

    def destination(self) -> tuple[float, float]:
        return self.host.destination(self.agent)

    @property
    def jam_reach_m(self) -> float:
        return float(self.host.knowledge.reach_m)

    def nearest_jam_point(self) -> tuple[float, float, float] | None:
        pts = self.known_jam_points()
        if not pts:
            return None
        x, y = self.position()
        d = [float(np.hypot(px - x, py - y)) for px, py in pts]
        k = int(np.argmin(d))
        return pts[k][0], pts[k][1], d[k]

    def set_turn(self, sign: int) -> None:
        if sign not in (-1, 0, 1):
            raise ValueError(f"set_turn: +1 (clockwise), -1 (counterclockwise) or 0, not {sign!r}")
        self.host.turn[self.agent] = int(sign)


class ProtocolHost:
    """Every protocol instance of a run, their timers and messages (see the module docstring)."""

    def __init__(self, env, n: int, classes: list[type], options: dict, *, motion, tables,
                 sharing, knowledge, entry_timeout_s: float, extrapolate: bool, table_writer=None):
        self.env, self.n = env, n
        self.motion, self.tables, self.sharing, self.knowledge = motion, tables, sharing, knowledge
        self.timeout, self.extrapolate = entry_timeout_s, extrapolate
        self.writer = table_writer
        self.columns = [name for name, _ in protocol_columns(classes)]
        self.names = [cls.__name__ for cls in classes]
        self.timers: dict[int, tuple[int, int, str]] = {}
        self._next_timer = 0
        self.send_frame: Callable | None = None  # the radio's send_message(src, t, Outgoing)
        self.instances: list[list[Protocol]] = []
        for k, cls in enumerate(classes):
            opts = dict(options.get(cls.__name__, {}))
            self.instances.append([cls(i, _AgentProvider(self, k, i), opts) for i in range(n)])
        #: the turn sense each agent's protocols set (+1 clockwise, -1 counterclockwise, 0: none):
        #: the controller's adaptive turn takes it (views.turn_hint)
        self.turn = np.zeros(n, dtype=np.int64)
        #: where agent i steers to (set by the engine: its current waypoint or the destination)
        self.destination: Callable = lambda i: (float("nan"), float("nan"))
        #: the protocols that put fields on beacons, and those that hear beacons
        self.fielders = [k for k, cls in enumerate(classes) if cls.beacon_fields is not Protocol.beacon_fields]
        self.hearers = [k for k, cls in enumerate(classes) if cls.on_beacon is not Protocol.on_beacon]
        #: whether beacons concern a protocol at all (the radio then calls beacon_sent / _arrived)
        self.beacons = bool(self.fielders or self.hearers)
        #: each sender's recent beacons' fields by send time: {src: {t: [fields per protocol]}}
        self.carried: list[dict[float, list]] = [{} for _ in range(n)]
        self.horizon_s = 10.0  # (longer than any delay: kept this long after it was sent)

    # ------------------------------------------------------------ the engine's calls
    def start(self) -> None:
        """Every instance's start(), at t = 0 (agent by agent, protocol by protocol)."""
        ev = at_heap_time(self.env, 0.0, Priority.RADIO)
        ev.callbacks.append(lambda _e: self._each("start"))

    def finish(self) -> None:
        self._each("finish")

    def _each(self, method: str) -> None:
        for i in range(self.n):
            for inst in (row[i] for row in self.instances):
                getattr(inst, method)()

    # ------------------------------------------------------------ timers
    def schedule(self, k: int, i: int, delay_s: float, name: str) -> int:
        handle = self._next_timer
        self._next_timer += 1
        self.timers[handle] = (k, i, name)
        ev = at_heap_time(self.env, self.env.now + delay_s, Priority.RADIO)
        ev.callbacks.append(lambda _e, h=handle: self._fire(h))
        return handle

    def _fire(self, handle: int) -> None:
        timer = self.timers.pop(handle, None)
        if timer is not None:
            k, i, name = timer
            self.instances[k][i].on_timer(name)

    # ------------------------------------------------------------ messages
    def send(self, src: int, out: Outgoing) -> None:
        self.send_frame(src, self.env.now, out)

    def arrived(self, dst: int, src: int, t_rx: float, out: Outgoing, quality: float) -> None:
        """An admitted copy of ``out`` from src reaches dst at t_rx (called at that instant)."""
        if out.dst is not None and out.dst != dst:
            return  # addressed to another agent: heard, not handed over
        self.instances[out.k][dst].on_message(Message(src, out.dst, out.payload, out.size_bytes, out.t_sent, t_rx,
                                                      float(quality)))

    def deliver_at(self, dst: int, src: int, t_rx: float, out: Outgoing, quality: float) -> None:
        """Hand the copy over at its arrival time (a SimPy event)."""
        ev = at_heap_time(self.env, t_rx, Priority.RADIO)
        ev.callbacks.append(lambda _e: self.arrived(dst, src, t_rx, out, quality))

    # ------------------------------------------------------------ beacons
    def beacon_sent(self, src: int, t: float) -> None:
        """src's beacon goes on air at t: its protocols' fields, kept for its receivers."""
        if not self.fielders:
            return
        mine = self.carried[src]
        while mine and next(iter(mine)) < t - self.horizon_s:  # (in send order: the oldest first)
            del mine[next(iter(mine))]
        fields = [None] * len(self.instances)
        for k in self.fielders:
            f = self.instances[k][src].beacon_fields()
            fields[k] = dict(f) if f else {}
        mine[t] = fields

    def beacon_arrived(self, dst: int, src: int, t_tx: float, t_rx: float, quality: float, x: float,
                       y: float) -> None:
        """An admitted copy of src's beacon of t_tx reaches dst at t_rx: handed over then."""
        if not self.hearers:
            return
        fields = self.carried[src].get(t_tx)

        def hand(_e):
            for k in self.hearers:
                f = fields[k] if fields is not None and fields[k] is not None else {}
                self.instances[k][dst].on_beacon(Beacon(src, f, x, y, t_tx, t_rx, float(quality)))

        ev = at_heap_time(self.env, t_rx, Priority.RADIO)
        ev.callbacks.append(hand)

    # ------------------------------------------------------------ what an agent knows
    def neighbours(self, i: int, t: float) -> list[Neighbour]:
        self.sharing.read_arrived_beacons(None, t)  # (as a control tick does: the table up to date)
        ri, cj, x, y, _vx, _vy, quality, age = table_entries(self.tables, t, self.timeout, self.extrapolate)
        mine = np.flatnonzero(ri == i)
        return [Neighbour(int(cj[k]), float(x[k]), float(y[k]), float(quality[k]), float(age[k]))
                for k in mine.tolist()]

    def known_points(self, i: int, t: float) -> list[tuple[float, float]]:
        kn = self.knowledge
        out = [(float(x), float(y)) for x, y in kn.config_xy] if t < kn.ttl else []
        for pid in kn.known[i]:
            p = kn.points[pid]
            if t - p.t_detected < kn.ttl:
                out.append((float(p.x), float(p.y)))
        return out

    def learn(self, i: int, x: float, y: float, t: float, source: int | None) -> bool:
        kn = self.knowledge
        if kn.knows_at(i, x, y, t):
            return False
        ids = kn.ids_at(x, y)
        peer = i if source is None else int(source)
        pid = ids[-1] if ids else kn.add_point(x, y, t, peer)
        return kn.learn(i, pid, t, peer, 0 if source is None else 1)

    def log(self, k: int, i: int, t: float, row: dict) -> None:
        if self.writer is None:
            return
        unknown = set(row) - set(self.columns)
        if unknown:
            raise ValueError(f"{self.names[k]}.log: {', '.join(sorted(unknown))} is not a declared column "
                             f"(columns: {', '.join(self.columns) or 'none'})")
        self.writer.append_row(float(t), int(i), self.names[k], *(row.get(c) for c in self.columns))


def beacon_bytes(classes: list[type]) -> int:
    """The bytes the protocols' fields add to every beacon."""
    total = 0
    for cls in classes:
        b = getattr(cls, "beacon_bytes", 0)
        if not isinstance(b, int) or isinstance(b, bool) or not 0 <= b <= 100:
            raise ValueError(f"{cls.__name__}.beacon_bytes = {b!r}: an int from 0 to 100")
        total += b
    return total


def load_protocols(specs: list[str]) -> list[type]:
    """The classes the config's ``protocols`` name, imported from trusted places only
    (cosim.plugins); ValueError naming the one that cannot be used."""
    from cosim.plugins import load_object

    out = []
    for spec in specs:
        obj = load_object(spec)
        if not (isinstance(obj, type) and issubclass(obj, Protocol)):
            raise ValueError(f"'{spec}' is not a subclass of cosim.Protocol")
        out.append(obj)
    protocol_columns(out)  # (their columns fit one table)
    beacon_bytes(out)
    return out
