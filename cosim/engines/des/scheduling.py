"""Scheduling: the one module that knows SimPy's internals.

SimPy orders its event heap by (time, priority, insertion id). Its ``Timeout``
always has priority NORMAL and is placed at ``now + delay``; the engine needs
two things SimPy has no public call for:

- events at a chosen **priority**, so that simultaneous events run in a fixed
  order (``Priority``: candidate rebuilds, then beacon windows, then packets,
  then samples, then control ticks, then oracle commits);
- events at an **exact** time (``now + (t - now)`` can round away from t), and
  a look at the **next event** in the heap (the beacon windows send every
  beacon that falls before it).

``At`` is a pre-triggered event modelled on SimPy's ``Timeout`` (it inlines
the same initialisation); ``next_event`` reads the heap's head. SimPy 4 keeps
``Environment._queue`` as a heap of ``(time, priority, id, event)`` tuples and
``_eid`` as an id counter; ``check_simpy_layout`` verifies that when an
engine starts, so a SimPy release that changes it fails loudly instead of
reordering events silently (tests/unit/engines/des/test_scheduling.py).
"""

from __future__ import annotations

import heapq
from enum import IntEnum

import simpy
from simpy.events import Event

__all__ = ["Priority", "At", "at_heap_time", "at_exact_time", "next_event", "check_simpy_layout"]


class Priority(IntEnum):
    """Order of simultaneous events (lower runs first).

    SimPy's own events share the heap: a process's start is URGENT (0) and its
    end, like ``Event.succeed``, NORMAL (1). ``RADIO`` equals URGENT and
    ``SAMPLE`` equals NORMAL, so the order against SimPy's events is fixed too.
    """

    #: candidate-graph rebuilds (the medium's view of who can hear whom)
    TOPOLOGY = -2
    #: the radio process waking to send a window of beacons
    BEACONS = -1
    #: single packets: a flooded report's arrival, per-beacon reference events (SimPy URGENT)
    RADIO = 0
    #: samples: written after the packets of the instant, before the ticks use them (SimPy NORMAL)
    SAMPLE = 1
    #: control ticks (and random-waypoint moves)
    CONTROL = 2
    #: oracle sharing: a detection joins the global list after every tick of its instant
    COMMIT = 3


class At(Event):
    """An event that has already succeeded, processed at time ``t`` with ``priority``.

    ``exact=False`` schedules it as SimPy schedules a ``Timeout`` (at ``now +
    max(0, t - now)``, which can round); ``exact=True`` at exactly ``t``.
    """

    def __init__(self, env: simpy.Environment, t: float, priority: Priority, exact: bool = False):
        # inlined from Event.__init__, as simpy.events.Timeout does
        self.env = env
        self.callbacks = []
        self._value = None
        self._ok = True
        if exact:
            if t < env.now:
                raise ValueError(f"time {t} is before now ({env.now})")
            heapq.heappush(env._queue, (t, int(priority), next(env._eid), self))
        else:
            env.schedule(self, int(priority), max(0.0, t - env.now))


def at_heap_time(env: simpy.Environment, t: float, priority: Priority) -> At:
    """An event at time t (as SimPy computes now + delay) with ``priority``."""
    return At(env, t, priority)


def at_exact_time(env: simpy.Environment, t: float, priority: Priority) -> At:
    """An event at exactly time t with ``priority``."""
    return At(env, t, priority, exact=True)


def next_event(env: simpy.Environment) -> tuple[float, int] | None:
    """(time, priority) of the next event in the heap, or None when it is empty."""
    q = env._queue
    if not q:
        return None
    return q[0][0], q[0][1]


def check_simpy_layout() -> None:
    """Fail loudly if SimPy's heap is not what this module assumes."""
    if (simpy.events.URGENT, simpy.events.NORMAL) != (Priority.RADIO, Priority.SAMPLE):
        raise RuntimeError(f"simpy {simpy.__version__}: URGENT/NORMAL are not 0/1; pin simpy<5")
    env = simpy.Environment()
    t = env.timeout(1.5)
    try:
        head = env._queue[0]
        eid = next(env._eid)
        ok = (isinstance(head, tuple) and len(head) == 4 and head[0] == 1.5 and head[1] == simpy.events.NORMAL
              and head[3] is t and isinstance(eid, int) and eid > head[2])
    except Exception as exc:  # attribute gone, not a tuple, not a counter
        raise RuntimeError(f"simpy {simpy.__version__}: its event heap is not the one cosim.engines.des was "
                           f"written for ({type(exc).__name__}: {exc}); pin simpy<5") from exc
    if not ok:
        raise RuntimeError(f"simpy {simpy.__version__}: Environment._queue entries are not "
                           "(time, priority, id, event); pin simpy<5")
