"""scheduling: named priorities, pre-triggered events, SimPy's heap read in one place."""

from __future__ import annotations

import heapq

import pytest
import simpy

from cosim.engines.des import scheduling
from cosim.engines.des.scheduling import Priority, at_exact_time, at_heap_time, check_simpy_layout, next_event


def test_priorities_keep_their_order_against_simpys_own_events():
    order = [Priority.TOPOLOGY, Priority.BEACONS, Priority.RADIO, Priority.SAMPLE, Priority.CONTROL, Priority.COMMIT]
    assert order == sorted(order) and len(set(order)) == len(order)
    # a process starts URGENT and ends NORMAL: packets share URGENT, samples NORMAL
    assert Priority.RADIO == simpy.events.URGENT and Priority.SAMPLE == simpy.events.NORMAL


def test_simultaneous_events_run_in_priority_order_whatever_the_order_they_were_made_in():
    env = simpy.Environment()
    ran = []
    for p in reversed(list(Priority)):
        at_heap_time(env, 2.0, p).callbacks.append(lambda _e, p=p: ran.append(p))
    env.run()
    assert ran == sorted(Priority) and env.now == 2.0


def test_at_exact_lands_on_the_time_where_now_plus_delay_rounds():
    # find a (now, t) whose now + (t - now) is not t in floating point
    env = simpy.Environment()
    now, t = 0.2, 0.9
    assert now + (t - now) != t
    env.run(until=now)
    a, b = at_heap_time(env, t, Priority.CONTROL), at_exact_time(env, t, Priority.CONTROL)
    times = {id(e): tt for tt, _p, _i, e in env._queue}
    assert times[id(b)] == t and times[id(a)] == now + (t - now)
    with pytest.raises(ValueError):
        at_exact_time(env, now - 1.0, Priority.CONTROL)


def test_events_are_already_triggered_and_resume_a_process_with_none():
    env = simpy.Environment()
    got = []

    def proc():
        got.append((yield at_heap_time(env, 1.5, Priority.SAMPLE)))
        got.append(env.now)

    env.process(proc())
    env.run()
    assert got == [None, 1.5]


def test_next_event_is_the_heads_time_and_priority():
    env = simpy.Environment()
    assert next_event(env) is None
    at_heap_time(env, 3.0, Priority.COMMIT)
    at_heap_time(env, 3.0, Priority.TOPOLOGY)
    at_heap_time(env, 4.0, Priority.TOPOLOGY)
    assert next_event(env) == (3.0, Priority.TOPOLOGY)


def test_the_layout_check_passes_on_this_simpy_and_fails_loudly_on_another(monkeypatch):
    check_simpy_layout()

    def three_tuples(self, event, priority=1, delay=0):  # a SimPy that dropped the insertion id
        heapq.heappush(self._queue, (self._now + delay, priority, event))

    monkeypatch.setattr(simpy.Environment, "schedule", three_tuples)
    with pytest.raises(RuntimeError, match="pin simpy<5"):
        scheduling.check_simpy_layout()
