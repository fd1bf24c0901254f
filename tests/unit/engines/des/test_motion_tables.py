"""Motion (held displacements) and the neighbour tables, on their own."""

from __future__ import annotations

import numpy as np

from cosim.engines.des.motion import Motion
from cosim.engines.des.tables import N_ENTRY, NeighbourTables, table_entries


def test_a_held_step_is_flown_over_one_period_and_is_continuous_at_a_new_hold():
    m = Motion(np.array([[0.0, 0.0], [10.0, 0.0]]), h=2.0)
    m.hold(0, 0.0, np.array([4.0, -2.0]))
    np.testing.assert_allclose(m.position(0, 1.0), [2.0, -1.0])
    np.testing.assert_allclose(m.position(0, 2.0), [4.0, -2.0])
    before = m.position(0, 1.5).copy()
    m.hold(0, 1.5, np.array([0.0, 2.0]))  # a new decision half way: no jump
    np.testing.assert_array_equal(m.position(0, 1.5), before)
    np.testing.assert_allclose(m.position(0, 3.5), before + [0.0, 2.0])
    np.testing.assert_array_equal(m.positions(1.0)[1], [10.0, 0.0])
    np.testing.assert_array_equal(m.positions_at(np.array([0, 0]), np.array([1.5, 2.5])),
                                  np.stack([m.position(0, 1.5), m.position(0, 2.5)]))
    np.testing.assert_allclose(m.speeds(), [1.0, 0.0])
    np.testing.assert_allclose(m.velocities()[0], [0.0, 1.0])


def test_hold_many_is_hold_one_by_one():
    q = np.random.default_rng(1).uniform(0, 100, (6, 2))
    a, b = Motion(q, 1.0), Motion(q, 1.0)
    steps = np.random.default_rng(2).normal(size=(6, 2))
    for m in (a, b):
        m.hold_many(np.arange(6), 0.0, steps)
    idx = np.array([1, 4])
    a.hold_many(idx, 0.4, steps[idx] * 2)
    for i in idx:
        b.hold(int(i), 0.4, steps[i] * 2)
    np.testing.assert_array_equal(a.q0, b.q0)
    np.testing.assert_array_equal(a.disp, b.disp)


def _block(t_rx, t_tx=0.0, x=1.0, carried=0):
    out = np.zeros(N_ENTRY + 1)
    out[:] = t_rx, t_tx, x, 2.0, 0.5, 0.0, 0.0, carried
    return out


def test_a_pending_beacon_becomes_the_entry_once_it_has_arrived():
    tb = NeighbourTables(4)
    tb.write_pending(np.array([0, 2]), 1, np.stack([_block(0.3, carried=2), _block(0.1, carried=0)]))
    r, c = tb.arrived(0.2)
    assert list(zip(r, c)) == [(2, 1)]
    carried, t_rx = tb.take_arrived(r, c, with_carried=True)
    assert list(carried) == [0] and list(t_rx) == [0.1]
    assert tb.entry_t_rx[2, 1] == 0.1 and tb.pending_t_rx[2, 1] == np.inf
    assert tb.arrived(0.2)[0].size == 0  # not twice
    r, c = tb.arrived(0.3)
    assert list(zip(r, c)) == [(0, 1)]
    assert tb.arrived_at(np.array([0]), 0.3, col=1)[0].tolist() == [0]


def test_valid_entries_are_the_young_ones_other_than_self_in_row_major_order():
    rng = np.random.default_rng(3)
    n = 7
    tb = NeighbourTables(n)
    dense = np.full((n, n), -np.inf)
    for _ in range(40):  # random writes, repeated links included
        r = rng.integers(0, n, 3)
        c = int(rng.integers(0, n))
        t = rng.uniform(0, 10, 3)
        vals = np.zeros((3, N_ENTRY))
        vals[:, 0] = t
        # duplicates within one write: the last one wins, as in the dense array
        tb.write_entries(r, c, vals)
        dense[r, c] = t
    for now, timeout in [(5.0, 100.0), (10.0, 3.0), (12.0, 1.0)]:  # time only goes on
        want = np.nonzero((now - dense < timeout) & ~np.eye(n, dtype=bool))
        got = tb.valid(now, timeout)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])


def test_table_entries_extrapolate_with_the_sent_velocity():
    tb = NeighbourTables(2)
    tb.write_entries(np.array([0]), 1, _block(1.0, t_tx=0.9, x=5.0)[None, :N_ENTRY])
    ri, cj, x, y, vx, vy, jam, age = table_entries(tb, 2.0, 5.0, extrapolate=False)
    assert (ri.tolist(), cj.tolist(), x.tolist(), age.tolist()) == ([0], [1], [5.0], [1.0])
    _, _, x2, _, _, _, _, _ = table_entries(tb, 2.0, 5.0, extrapolate=True)
    assert x2[0] == 5.0 + 0.5 * (2.0 - 0.9)


def test_several_receivers_read_by_their_own_times_as_each_on_its_own():
    """arrived_by (rows at their own times) and informative_arrivals give, row by row, the row's
    pending beacons arrived by its time and the earliest arrival of one carrying points unread."""
    n = 12
    rng = np.random.default_rng(5)
    tb = NeighbourTables(n)
    r, c = rng.integers(0, n, 60), rng.integers(0, n, 60)
    blocks = np.stack([_block(t, carried=k) for t, k in zip(rng.uniform(0, 1, 60), rng.integers(0, 4, 60))])
    tb.write_pending(r, c, blocks)
    read = tb.store.array("jams_read")
    read[tb.slots(r, c)] = rng.integers(0, 3, 60)
    rows = np.array([3, 0, 7, 11, 5])
    ts = rng.uniform(0, 1, len(rows))
    rr, cc, ss, own = tb.arrived_by(rows, ts)
    written = sorted(set(zip(r.tolist(), c.tolist())))  # every link written, row-major
    due = [(i, j) for i, t in zip(rows.tolist(), ts.tolist()) for (i_, j) in written
           if i_ == i and tb.pending_t_rx[i, j] <= t]
    assert list(zip(rr.tolist(), cc.tolist())) == due
    assert ss.tolist() == tb.slots(rr, cc).tolist()
    by_row = dict(zip(rows.tolist(), ts.tolist()))
    assert len(rr) > 5 and all(tb.pending_t_rx[i, j] <= by_row[i] for i, j in zip(rr.tolist(), cc.tolist()))
    expect = [min([tb.pending_t_rx[i, j] for (i_, j) in written
                   if i_ == i and tb.pending_carried[i, j] > read[tb.slots(np.array([i]), j)[0]]], default=np.inf)
              for i in rows.tolist()]
    assert tb.informative_arrivals(own).tolist() == expect and np.isfinite(expect).sum() >= 2
