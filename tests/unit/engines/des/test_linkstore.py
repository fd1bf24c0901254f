"""cosim.engines.des.linkstore: per-link fields read and written exactly like the dense (n, n) arrays they
replace, in memory proportional to the links written."""

import numpy as np
import pytest

from cosim.engines.des.linkstore import LinkStore, split_keys
from cosim.engines.des.tables import N_ENTRY, NeighbourTables


@pytest.mark.parametrize("seed", range(4))
def test_fields_behave_like_dense_arrays_through_growth_and_repeated_pairs(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 60))
    st = LinkStore(n, capacity=4)  # grows many times
    f = st.field("f")
    b = st.field("b", (3,), default=np.array([np.inf, 0.0, -1.0]))
    k = st.field("k", (), np.int64, -1)
    dense_f, dense_k = np.zeros((n, n)), np.full((n, n), -1, np.int64)
    dense_b = np.zeros((n, n, 3))
    dense_b[...] = [np.inf, 0.0, -1.0]
    col1 = b.col(1)
    for _ in range(300):
        m = int(rng.integers(1, 40))
        r, c = rng.integers(0, n, m), rng.integers(0, n, m)  # repeated pairs too: the last write wins
        v = rng.normal(size=m)
        op = rng.integers(0, 6)
        if op == 5 and st.count > 2:  # renumbered: every pair reads and writes as before
            used = np.arange(1, st.count)
            first = rng.permutation(used)[: int(rng.integers(1, len(used) + 1))]
            before = st.find(st.keys[used])
            new_of_old = st.reorder(first)
            assert np.array_equal(new_of_old[first], np.arange(1, len(first) + 1))
            assert np.array_equal(st.find(st.keys[new_of_old[used]]), new_of_old[before])
            assert sorted(new_of_old.tolist()) == list(range(st.count))
            continue
        if op == 0:
            f[r, c] = v
            dense_f[r, c] = v
        elif op == 1:
            blk = rng.normal(size=(m, 3))
            b[r, c] = blk
            dense_b[r, c] = blk
        elif op == 2:
            k[r, c] = (v * 100).astype(np.int64)
            dense_k[r, c] = (v * 100).astype(np.int64)
        elif op == 3:
            col = int(rng.integers(0, n))
            col1[r, col] = v  # a scalar column, as tables write one sender's links
            dense_b[r, col, 1] = v
        else:
            i = int(rng.integers(0, n))
            f[i, :] = 7.0  # every pair of row i written so far
            written = np.zeros(n, bool)
            _, s = st.row_slots(i)
            written[st.keys[s] % n] = True
            dense_f[i, written] = 7.0
        q_r, q_c = rng.integers(0, n, 50), rng.integers(0, n, 50)
        np.testing.assert_array_equal(f[q_r, q_c], dense_f[q_r, q_c])
        np.testing.assert_array_equal(b[q_r, q_c], dense_b[q_r, q_c])
        np.testing.assert_array_equal(col1[q_r, q_c], dense_b[q_r, q_c, 1])
        np.testing.assert_array_equal(k[q_r, q_c], dense_k[q_r, q_c])
    np.testing.assert_array_equal(f.dense(), dense_f)
    np.testing.assert_array_equal(b.dense(), dense_b)
    np.testing.assert_array_equal(col1.dense(), dense_b[..., 1])
    i = int(rng.integers(0, n))
    np.testing.assert_array_equal(f[i], dense_f[i])
    np.testing.assert_array_equal(b[i], dense_b[i])
    assert f[int(q_r[0]), int(q_c[0])] == dense_f[q_r[0], q_c[0]]  # scalar indices give a scalar


def test_memory_follows_the_links_not_n_squared():
    tb = NeighbourTables(1_000_000)  # dense tables would need 1e12 x 15 doubles
    empty = tb.nbytes
    assert empty < 2_000_000
    rng = np.random.default_rng(0)
    k = 200_000
    rows = rng.integers(0, 1_000_000, k)
    block = np.zeros((k, N_ENTRY + 1))
    block[:, 0] = 1.0
    tb.write_pending(rows, (rows + 1) % 1_000_000, block)
    per_link = (tb.nbytes - empty) / k
    assert 100 < per_link < 600  # the fields (17 numbers) and the hash table, per link
    r, c = tb.arrived(2.0)
    assert len(r) == len(np.unique(rows)) and np.all(c == (r + 1) % 1_000_000)


def test_row_index_gives_each_rows_pairs_as_a_scan_does():
    n = 50
    rng = np.random.default_rng(3)
    indexed, scanned = LinkStore(n, capacity=4, row_index=True), LinkStore(n, capacity=4)
    for step in range(30):  # keys made in batches, rows read in between (and growth on the way)
        k = rng.integers(0, 12)
        r, c = rng.integers(0, n, k), rng.integers(0, n, k)
        assert np.array_equal(indexed.slots(r, c, create=True), scanned.slots(r, c, create=True))
        for i in rng.integers(0, n, 5).tolist() + [0, n - 1]:
            ci, si = indexed.row_slots(i)
            cs, ss = scanned.row_slots(i)
            assert np.array_equal(ci, cs) and np.array_equal(si, ss)
            assert np.all(np.diff(ci) > 0)  # by column
        if step % 7 == 6 and indexed.count > 1:  # both renumbered alike: the index follows
            first = rng.permutation(np.arange(1, indexed.count))[: indexed.count // 2]
            assert np.array_equal(indexed.reorder(first), scanned.reorder(first))
        rows = rng.integers(0, n, rng.integers(0, 8))  # several rows at once, repeats allowed
        for st in (indexed, scanned):
            c, s, cnt = st.rows_slots(rows)
            one = [st.row_slots(int(i)) for i in rows]
            assert cnt.tolist() == [len(x[0]) for x in one]
            assert c.tolist() == [int(v) for x in one for v in x[0]]
            assert s.tolist() == [int(v) for x in one for v in x[1]]
    # and they are the pairs written: every (row, column) made, nothing else
    made = {(int(key) // n, int(key) % n) for key in scanned.keys[1:scanned.count]}
    listed = {(i, int(j)) for i in range(n) for j in indexed.row_slots(i)[0]}
    assert made == listed and len(made) > 50


def test_tables_renumbered_between_writes_and_reads_read_the_same():
    """Pending beacons and entries written, the slots renumbered, then read: the same links and
    values as with no renumbering (the tables' lists of links follow the store)."""
    rng = np.random.default_rng(5)
    n = 40
    seen = []
    for reorder in (False, True):
        tb = NeighbourTables(n)
        rng = np.random.default_rng(5)
        out = []
        for step in range(40):
            k = int(rng.integers(1, 60))
            r, c = rng.integers(0, n, k), rng.integers(0, n, k)
            block = rng.uniform(0, 1, (k, N_ENTRY + 1))
            block[:, 0] = step + rng.uniform(0, 2, k)  # arrival times, some in the future
            if rng.random() < 0.5:
                tb.write_pending(r, c, block)
            else:
                tb.write_entries(r, c, block[:, :N_ENTRY])
            if reorder and tb.store.count > 2:
                used = np.arange(1, tb.store.count)
                tb.store.reorder(rng.permutation(used)[: len(used) // 2])
            else:
                rng.permutation(np.arange(1, tb.store.count))  # the same draws either way
            ar, ac, s = tb.arrived(step + 1.0, with_slots=True)
            tb.take_arrived(ar, ac, False, slots=s)
            vr, vc, vs = tb.valid(step + 1.0, 5.0, with_slots=True)
            o = np.lexsort((ac, ar))
            out.append((ar[o].tolist(), ac[o].tolist(), vr.tolist(), vc.tolist(),
                        tb.store.array("entry")[vs].tolist()))
        seen.append(out)
    assert seen[0] == seen[1]
    assert sum(len(x[2]) for x in seen[0]) > 1000


@pytest.mark.parametrize("n", [1, 7, 1000, 10_000, 46_341])
def test_split_keys_gives_numpys_quotient_and_remainder(n):
    rng = np.random.default_rng(n)
    keys = np.concatenate([[0, n - 1, n, n * n - 1], rng.integers(0, n * n, 5000)]).astype(np.int64)
    rows, cols = split_keys(keys, n)
    np.testing.assert_array_equal(rows, keys // n)
    np.testing.assert_array_equal(cols, keys % n)
    assert rows.dtype == cols.dtype == np.int64
