"""Jam sharing rules and the jam knowledge on their own (no medium, no engine)."""

from __future__ import annotations

import numpy as np
import simpy

from cosim.engines.des.knowledge import JamKnowledge
from cosim.engines.des.scheduling import Priority, at_heap_time
from cosim.engines.des.sharing import Flood, Oracle, Piggyback
from cosim.engines.des.tables import N_ENTRY, NeighbourTables


class Events(list):
    def __call__(self, t, agent, kind, x, y, **kw):
        self.append((t, agent, kind, kw))

    def kinds(self, kind):
        return [e for e in self if e[2] == kind]


def _parts(n=3, config_points=()):
    ev = Events()
    kn = JamKnowledge(n, config_points, reach_m=25.0, event=ev, position=lambda i, t: np.array([float(i), 0.0]))
    return kn, NeighbourTables(n), ev


def _pending(tb, dst, src, t_rx, carried):
    block = np.zeros((1, N_ENTRY + 1))
    block[0, 0] = t_rx
    block[0, N_ENTRY] = carried
    tb.write_pending(np.array([dst]), src, block)


def test_piggyback_a_receiver_learns_what_an_arrived_beacon_carried_with_one_hop_more():
    kn, tb, ev = _parts()
    pig = Piggyback(kn, tb, ev)
    p0 = kn.add_point(5.0, 5.0, 1.0, 1)
    pig.detected(1, p0, 1.0)
    p1 = kn.add_point(9.0, 9.0, 2.0, 2)
    kn.add_known(1, p1, 3)  # agent 1 learned p1 over 3 hops
    _pending(tb, 0, 1, 2.5, carried=2)
    pig.read_arrived_beacons(None, 2.0)  # not arrived yet
    assert kn.known[0] == []
    pig.read_arrived_beacons(None, 2.5)
    assert kn.known[0] == [p0, p1] and kn.hops[0, p0] == 1 and kn.hops[0, p1] == 4
    learned = ev.kinds("jam_learned")
    assert [(e[1], e[3]["peer"], e[3]["hops"], e[3]["latency_s"]) for e in learned] == [(0, 1, 1, 1.5), (0, 1, 4, 0.5)]
    assert tb.jams_read[0, 1] == 2
    _pending(tb, 0, 1, 3.0, carried=2)  # the same count again: nothing new, no event
    pig.read_arrived_beacons(None, 3.0)
    assert len(ev.kinds("jam_learned")) == 2


def test_piggyback_announces_each_carried_point_once():
    kn, tb, ev = _parts()
    pig = Piggyback(kn, tb, ev)
    pid = kn.add_point(5.0, 5.0, 1.0, 1)
    pig.detected(1, pid, 1.0)
    for t in (1.2, 1.4):
        pig.announce(1, t, kn.position)
    assert [(e[0], e[1], e[3]["hops"]) for e in ev.kinds("jam_sent")] == [(1.2, 1, 0)]
    assert pig.carried_counts(np.array([0, 1])).tolist() == [0, 1]


def test_flood_reports_after_reconnection_and_relays_each_point_once():
    kn, tb, ev = _parts(4)
    fl = Flood(kn, tb, ev, ttl=2)
    sent = []
    fl.send = lambda src, t, report: sent.append((src, t, report))
    pid = kn.add_point(5.0, 5.0, 1.0, 0)
    fl.detected(0, pid, 1.0)
    assert fl.has_work().tolist() == [True, False, False, False]
    fl.after_tick(0, 2.0)
    assert sent == [(0, 2.0, (pid, 0, 2))] and not fl.has_work().any()
    fl.on_report(1, 0, 2.01, (pid, 0, 2))  # learns, relays with ttl 1
    fl.on_report(1, 2, 2.02, (pid, 1, 1))  # a duplicate: ignored
    fl.on_report(2, 1, 2.03, (pid, 1, 1))  # learns, ttl exhausted: no relay
    assert sent[1:] == [(1, 2.01, (pid, 1, 1))]
    assert kn.hops[1, pid] == 1 and kn.hops[2, pid] == 2 and kn.hops[3, pid] == -1
    many = [kn.add_point(float(k), 0.0, 3.0, 0) for k in range(40)]  # per-point arrays grow
    fl.on_report(3, 0, 3.1, (many[-1], 0, 1))
    assert fl.seen[3, many[-1]] and kn.hops[3, many[-1]] == 1


def test_oracle_commits_after_every_tick_of_the_instant_and_everyone_knows():
    env = simpy.Environment()
    kn, tb, ev = _parts(3)
    orc = Oracle(kn, tb, ev, env, positions=lambda t: np.zeros((3, 2)))
    seen_at_tick = []

    def tick():
        yield at_heap_time(env, 4.0, Priority.CONTROL)
        pid = kn.add_point(1.0, 2.0, 4.0, 2)
        orc.detected(2, pid, 4.0)
        assert orc.knows_point_at(0, 1.0, 2.0)  # pending this instant: not detected twice
        seen_at_tick.append(kn.n_known(0))

    def later_tick():
        yield at_heap_time(env, 4.0, Priority.CONTROL)
        seen_at_tick.append(kn.n_known(1))

    env.process(tick())
    env.process(later_tick())
    env.run()
    assert seen_at_tick == [0, 0]  # nobody knew it during the ticks of its instant
    assert [kn.n_known(i) for i in range(3)] == [1, 1, 1]
    assert sorted(e[1] for e in ev.kinds("jam_learned")) == [0, 1]


def test_nearest_known_point_only_among_the_agents_own_and_first_learned_on_ties():
    kn, _, _ = _parts(2, config_points=[(100.0, 100.0)])
    a = kn.add_point(3.0, 4.0, 0.0, 0)  # 5 m from the origin
    b = kn.add_point(-3.0, 4.0, 0.0, 1)  # also 5 m
    kn.add_known(0, b, 0)
    kn.add_known(0, a, 1)
    q = np.zeros((2, 2))
    near, d0 = kn.nearest(q)
    assert near[0].tolist() == [-3.0, 4.0] and d0[0] == 5.0  # tie: the one learned first
    assert d0[1] == np.inf and near[1].tolist() == [0.0, 0.0]  # knows only the far config point
    assert kn.knows_at(1, 100.0, 100.0) and not kn.knows_at(1, 3.0, 4.0) and kn.knows_at(0, 3.0, 4.0)


def test_learning_a_beacons_points_at_once_equals_learning_them_one_by_one():
    """``learn_many`` leaves the lists, ranks, hops and events that ``learn`` one point at a time
    leaves (points given in the config ahead of the registry, the arrays grown on the way)."""
    rng = np.random.default_rng(2)
    made = []
    given = {}  # (agent, point) -> (time, hops) learned
    for batch in (False, True):
        log = []
        kn = JamKnowledge(6, [[1.0, 1.0], [2.0, 2.0]], 30.0,
                          lambda *a, **k: log.append((a, sorted(k.items()))), lambda i, t: np.array([i, t]))  # noqa: B023 (used in this pass)
        rng = np.random.default_rng(2)
        for pid in range(40):  # more points than the arrays first hold
            kn.add_point(float(pid), -float(pid), 0.1 * pid, int(rng.integers(0, 6)))
        for step in range(30):
            i = int(rng.integers(0, 6))
            unknown = [p for p in rng.permutation(40)[: int(rng.integers(0, 9))].tolist() if kn.hops[i, p] < 0]
            hops = rng.integers(1, 5, len(unknown)).tolist()
            t = 5.0 + step
            given.update({(i, p): (t, h) for p, h in zip(unknown, hops)})
            if batch:
                kn.learn_many(i, unknown, t, 99, hops)
            else:
                for p, h in zip(unknown, hops):
                    assert kn.learn(i, p, t, 99, h)
        made.append((kn.known, kn.known_len.copy(), kn.rank.copy(), kn.hops.copy(), log))
    (k1, l1, r1, h1, e1), (k2, l2, r2, h2, e2) = made
    assert k1 == k2 and sum(map(len, k1)) > 60
    np.testing.assert_array_equal(l1, l2)
    np.testing.assert_array_equal(r1, r2)
    np.testing.assert_array_equal(h1, h2)
    assert e1 == e2 and len(e1) == sum(map(len, k1))
    # and what they leave is what the lists say, computed here: each point's rank is its place in
    # the agent's list (after the two config points), each event names the agent and the point
    for i, lst in enumerate(k1):
        assert l1[i] == len(lst) and len(set(lst)) == len(lst)
        assert kn.known_array(i).tolist() == lst  # the array copy that long readings use
        for place, pid in enumerate(lst):
            assert r1[i, 2 + pid] == 2 + place and h1[i, pid] >= 1
    for i, lst in enumerate(k1):  # an agent's events, in order, are its list (point pid at (pid, -pid))
        mine = [(*a, dict(k)) for a, k in e1 if a[1] == i]
        # (at position (i, t) by the test's position function; point pid detected at 0.1 pid)
        assert mine == [(given[i, pid][0], i, "jam_learned", float(i), given[i, pid][0],
                         {"jam": (float(pid), -float(pid)), "peer": 99, "hops": given[i, pid][1],
                          "latency_s": given[i, pid][0] - 0.1 * pid}) for pid in lst]


def _all_in_reach(kn, q, t):
    """The nearest known points from every point within reach (the method for the hard cases)."""
    return kn._nearest_in_reach(np.arange(kn.n), q, t, q.copy(), np.full(kn.n, np.inf))


def test_nearest_from_the_two_nearest_is_the_nearest_from_all_in_reach():
    """The tree's two nearest points answer most agents; ties (symmetric points, points at one
    position), nearest points an agent does not know or that expired, points at the edge of the
    reach and agents on a point go through every point in reach: both ways give the same
    positions and distances, to the bit."""
    rng = np.random.default_rng(11)
    fast_used = hard_cases = 0
    for trial in range(60):
        n = int(rng.integers(1, 40))
        grid = np.array([[x, y] for x in (0.0, 10.0, 20.0) for y in (0.0, 10.0, 20.0)])  # symmetric
        config = grid if trial % 3 == 0 else rng.uniform(-30, 30, (int(rng.integers(0, 4)), 2))
        kn = JamKnowledge(n, config, reach_m=25.0, event=lambda *a, **k: None, position=lambda i, t: np.zeros(2),
                          ttl_s=None if trial % 2 else 30.0)
        for _ in range(int(rng.integers(0, 60))):
            x, y = rng.uniform(-40, 40, 2) if rng.random() < 0.8 else grid[rng.integers(len(grid))]
            if kn.points and rng.random() < 0.1:  # a second point at the position of an earlier one
                p = kn.points[int(rng.integers(len(kn.points)))]
                x, y = p.x, p.y
            pid = kn.add_point(float(x), float(y), float(rng.uniform(0, 50)), 0)
            kn.add_known(np.flatnonzero(rng.random(n) < 0.7), pid, 1)
        q = rng.uniform(-40, 40, (n, 2))
        q[: n // 4] = np.array([5.0, 5.0])  # equidistant from four grid points
        if kn.points:
            p = kn.points[0]
            q[n // 4: n // 3] = [p.x, p.y]  # on a point
            q[n // 3: n // 2] = [p.x + 25.0, p.y]  # at the edge of the reach
        t = float(rng.uniform(0, 80))
        assert all(kn.known_array(i).tolist() == kn.known[i] for i in range(n))  # (add_known's copies)
        full = kn._nearest_in_reach
        hard = []  # the agents nearest() sends through every point in reach
        kn._nearest_in_reach = lambda agents, *a: (hard.extend(agents.tolist()), full(agents, *a))[1]  # noqa: B023
        near, d0 = kn.nearest(q, t)
        del kn._nearest_in_reach
        if kn.k0 + len(kn.points) == 0:  # no point at all: own positions, inf
            assert near.tobytes() == q.tobytes() and np.isinf(d0).all()
            continue
        ref_near, ref_d0 = _all_in_reach(kn, q, t)
        assert near.tobytes() == ref_near.tobytes() and d0.tobytes() == ref_d0.tobytes(), trial
        if kn.k0 + len(kn.points) >= 2:
            fast_used += n - len(hard)
            hard_cases += len(hard)
    assert fast_used > 300 and hard_cases > 100, (fast_used, hard_cases)  # both ways taken, often


def _state(kn):
    return ([list(x) for x in kn.known], kn.known_len.tolist(), kn.rank.tolist(), kn.hops.tolist(),
            [kn.known_array(i).tolist() for i in range(kn.n)])


def test_learn_batch_is_learn_many_call_after_call():
    """The same lists, arrays and events as the calls one after another, an agent in several
    calls and lists long enough to grow the array of lists."""
    rows = []

    def make():
        rows.clear()
        kn = JamKnowledge(5, [[0.0, 0.0]], 25.0, event=lambda *a, **k: None,
                          position=lambda i, t: np.array([10.0 * i + t, -t]), events=lambda kind, r: rows.extend(r))
        for k in range(40):
            kn.add_point(float(k), 2.0 * k, 0.1 * k, k % 5)
        kn.learn_many(2, [3, 1], 0.5, 4, [1, 2])
        return kn

    calls = [(2, [0, 7, 9], 1.0, 3, [2, 1, 3]), (4, list(range(10, 30)), 1.5, 2, list(range(20))),
             (2, [5] + list(range(30, 40)), 2.0, 0, [4] * 11), (0, [8], 2.5, 1, [1])]
    one = make()
    for i, p, t, peer, h in calls:
        one.learn_many(i, p, t, peer, h)
    want, want_rows = _state(one), list(rows)
    two = make()
    cut = np.cumsum([0] + [len(c[1]) for c in calls])
    two.learn_batch(np.array([c[0] for c in calls]), cut, np.concatenate([c[1] for c in calls]),
                    np.array([c[2] for c in calls]), np.array([c[3] for c in calls]),
                    np.concatenate([c[4] for c in calls]))
    assert _state(two) == want and rows == want_rows and len(want_rows) == 2 + 35
