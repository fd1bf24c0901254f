"""Per-link state in memory proportional to the links used, not to n^2.

A ``LinkStore`` gives every (row, column) pair that was ever written a slot, through a hash table
of numpy arrays (open addressing, linear probing, vectorised over a batch of keys), and keeps each
field as one array over the slots. A ``LinkField`` reads and writes like the dense (n, n) array it
replaces: ``f[rows, cols]`` gathers (a pair never written reads the field's default, as a fresh
dense array would), ``f[rows, cols] = v`` scatters (the last of repeated pairs wins, as numpy's
fancy assignment does), ``f[i, :] = v`` sets every pair of row i written so far, and ``f[i]``
returns row i as a dense (n,) array. Slot 0 holds the defaults and is never written.

Which slot a pair has is the store's own business: ``reorder`` renumbers them (so that the links
read together lie together in memory), and whoever keeps slot numbers across calls registers a
callback (``on_reorder``) that is handed the renumbering.
"""

from __future__ import annotations

import numpy as np

__all__ = ["LinkStore", "LinkField", "split_keys"]

_EMPTY = -1
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


def split_keys(keys: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(keys // n, keys % n) of non-negative keys (row x n + column), the same integers: the
    remainder as keys - rows x n, because numpy's int64 ``%`` costs about ten times its ``//``
    (measured on 40,000 keys: 400 against 46 us)."""
    rows = keys // n
    return rows, keys - rows * n


class LinkStore:
    """Slots for (row, col) pairs of an n x n relation, and the per-slot fields."""

    def __init__(self, n: int, capacity: int = 1024, row_index: bool = False):
        self.n = n
        self.count = 1  # slot 0: the defaults
        self._bits = max(10, int(np.ceil(np.log2(max(capacity, 2) * 2))))
        self._hkeys = np.full(1 << self._bits, _EMPTY, dtype=np.int64)
        self._hslots = np.zeros(1 << self._bits, dtype=np.int64)
        self._cap = max(capacity, 16)
        self.keys = np.full(self._cap, _EMPTY, dtype=np.int64)  # the key of each slot
        self._fields: dict[str, tuple[np.ndarray, object]] = {}
        #: with ``row_index``: every key made so far, sorted, and its slot (merged in when a row is
        #: read after new keys were made), so that a row's pairs cost a search, not every link
        self._row_index = row_index
        self._skeys = np.zeros(0, dtype=np.int64)
        self._sslots = np.zeros(0, dtype=np.int64)
        self._indexed = 1  # slots below this are in the sorted index
        self._on_reorder: list = []

    # ------------------------------------------------------------ fields
    def field(self, name: str, shape: tuple = (), dtype=float, default=0) -> LinkField:
        """A field of ``shape`` per link (e.g. (8,) for a block), read as ``default`` where unwritten."""
        arr = np.empty((self._cap, *shape), dtype=dtype)
        arr[...] = default
        self._fields[name] = (arr, default)
        return LinkField(self, name)

    def array(self, name: str) -> np.ndarray:
        return self._fields[name][0]

    @property
    def nbytes(self) -> int:
        return (self._hkeys.nbytes + self._hslots.nbytes + self.keys.nbytes + self._skeys.nbytes + self._sslots.nbytes
                + sum(a.nbytes for a, _ in self._fields.values()))

    # ------------------------------------------------------------ keys -> slots
    def _hash(self, keys: np.ndarray) -> np.ndarray:
        return ((keys.astype(np.uint64) * _GOLDEN) >> np.uint64(64 - self._bits)).astype(np.int64)

    def find(self, keys: np.ndarray) -> np.ndarray:
        """The slot of each key (0 where it was never added)."""
        keys = np.asarray(keys, dtype=np.int64).ravel()
        out = np.zeros(len(keys), dtype=np.int64)
        if not len(keys):
            return out
        mask = (1 << self._bits) - 1
        pos = self._hash(keys)
        todo = np.arange(len(keys))
        hk, hs = self._hkeys, self._hslots
        while len(todo):
            p = pos[todo]
            at = hk[p]
            hit = at == keys[todo]
            if hit.any():
                out[todo[hit]] = hs[p[hit]]
            go = ~hit & (at != _EMPTY)
            todo = todo[go]
            pos[todo] = (p[go] + 1) & mask
        return out

    def add(self, keys: np.ndarray) -> np.ndarray:
        """The slot of each key, giving new keys new slots (in order of first appearance)."""
        keys = np.asarray(keys, dtype=np.int64).ravel()
        slots = self.find(keys)
        new = slots == 0
        if not new.any():
            return slots
        fresh, first = np.unique(keys[new], return_index=True)
        fresh = fresh[np.argsort(first)]  # first appearance
        m = len(fresh)
        self._reserve(self.count + m)
        ids = np.arange(self.count, self.count + m, dtype=np.int64)
        self.count += m
        self.keys[ids] = fresh
        self._insert(fresh, ids)
        return self.find(keys)

    def _insert(self, keys: np.ndarray, ids: np.ndarray) -> None:
        """Put distinct keys (absent so far) into the hash table."""
        if 2 * (self.count + 1) > (1 << self._bits):
            self._rehash(self._bits + max(1, int(np.ceil(np.log2(2 * (self.count + 1) / (1 << self._bits))))))
            return  # the rehash inserted every slot's key, these included
        mask = (1 << self._bits) - 1
        pos = self._hash(keys)
        todo = np.arange(len(keys))
        hk, hs = self._hkeys, self._hslots
        while len(todo):
            p = pos[todo]
            empty = hk[p] == _EMPTY
            cand = todo[empty]
            hk[p[empty]] = keys[cand]  # several may claim one place: the last write wins
            won = hk[p[empty]] == keys[cand]
            hs[p[empty][won]] = ids[cand[won]]
            done = np.zeros(len(todo), bool)
            done[np.nonzero(empty)[0][won]] = True
            todo = todo[~done]
            pos[todo] = (pos[todo] + 1) & mask

    def _rehash(self, bits: int) -> None:
        self._bits = bits
        self._hkeys = np.full(1 << bits, _EMPTY, dtype=np.int64)
        self._hslots = np.zeros(1 << bits, dtype=np.int64)
        ids = np.arange(1, self.count, dtype=np.int64)
        self._insert(self.keys[ids], ids)

    def _reserve(self, size: int) -> None:
        if size <= self._cap:
            return
        cap = self._cap
        while cap < size:
            cap *= 2
        self.keys = np.concatenate([self.keys, np.full(cap - self._cap, _EMPTY, dtype=np.int64)])
        for name, (arr, default) in self._fields.items():
            grown = np.empty((cap, *arr.shape[1:]), dtype=arr.dtype)
            grown[: self._cap] = arr
            grown[self._cap:] = default
            self._fields[name] = (grown, default)
        self._cap = cap

    # ------------------------------------------------------------ renumbering
    def on_reorder(self, callback) -> None:
        """``callback(new_of_old)`` after every ``reorder``: slot s is now ``new_of_old[s]``."""
        self._on_reorder.append(callback)

    def reorder(self, first: np.ndarray) -> np.ndarray:
        """Renumber the slots: the distinct slots ``first`` become 1, 2, ... in that order, every
        other slot in use follows in its old order. Every field moves with its slot, so each pair
        reads and writes as before; returns ``new_of_old`` (slot s is now ``new_of_old[s]``)."""
        first = np.asarray(first, dtype=np.int64)
        c = self.count
        self._sync_rows()
        rest = np.ones(c, bool)
        rest[0] = False
        rest[first] = False
        old_of_new = np.concatenate([[0], first, np.flatnonzero(rest)])
        if len(old_of_new) != c:
            raise ValueError("reorder: the first slots must be distinct slots in use")
        new_of_old = np.empty(c, dtype=np.int64)
        new_of_old[old_of_new] = np.arange(c, dtype=np.int64)
        self.keys[:c] = self.keys[old_of_new]
        for arr, _ in self._fields.values():  # in place: arrays held by callers stay valid
            arr[:c] = np.take(arr, old_of_new, axis=0)
        self._hslots = new_of_old[self._hslots]  # an empty place holds 0, which stays 0
        self._sslots = new_of_old[self._sslots]
        for callback in self._on_reorder:
            callback(new_of_old)
        return new_of_old

    # ------------------------------------------------------------ (rows, cols) -> slots
    def slots(self, rows, cols, create: bool = False) -> np.ndarray:
        r = np.asarray(rows, dtype=np.int64)
        c = np.asarray(cols, dtype=np.int64)
        r, c = np.broadcast_arrays(r, c)
        k = (r * self.n + c).ravel()
        s = self.add(k) if create else self.find(k)
        return s.reshape(r.shape)

    def row_slots(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """(columns, slots) of every pair of row i written so far, by column."""
        if self._row_index:
            self._sync_rows()
            lo, hi = np.searchsorted(self._skeys, (i * self.n, i * self.n + self.n))
            return self._skeys[lo:hi] - i * self.n, self._sslots[lo:hi]
        used = self.keys[1:self.count]
        m = np.nonzero(used // self.n == i)[0]
        cols = split_keys(used[m], self.n)[1]
        o = np.argsort(cols)
        return cols[o], m[o] + 1

    def rows_slots(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(columns, slots, counts) of every pair of each of ``rows`` written so far: by row as
        given, then by column (``row_slots`` of each, concatenated; ``counts`` per row)."""
        rows = np.asarray(rows, dtype=np.int64)
        if not self._row_index:
            got = [self.row_slots(int(i)) for i in rows]
            cnt = np.array([len(c) for c, _ in got], dtype=np.int64)
            cat = (lambda k: np.concatenate([x[k] for x in got])) if got else (lambda k: np.zeros(0, np.int64))
            return cat(0), cat(1), cnt
        self._sync_rows()
        lo = np.searchsorted(self._skeys, rows * self.n)
        hi = np.searchsorted(self._skeys, rows * self.n + self.n)
        cnt = hi - lo
        # the index ranges lo..hi-1 of every row, concatenated
        idx = np.arange(int(cnt.sum()), dtype=np.int64) + np.repeat(lo - (np.cumsum(cnt) - cnt), cnt)
        return self._skeys[idx] - np.repeat(rows, cnt) * self.n, self._sslots[idx], cnt

    def _sync_rows(self) -> None:
        """Merge the keys made since the last row read into the sorted index."""
        if self._indexed == self.count:
            return
        ids = np.arange(self._indexed, self.count, dtype=np.int64)
        k = self.keys[ids]
        o = np.argsort(k)
        k, ids = k[o], ids[o]
        at = np.searchsorted(self._skeys, k)
        self._skeys = np.insert(self._skeys, at, k)
        self._sslots = np.insert(self._sslots, at, ids)
        self._indexed = self.count


class LinkField:
    """One field of a ``LinkStore``, indexed like a dense (n, n[, ...]) array (see the module)."""

    def __init__(self, store: LinkStore, name: str, column: int | None = None):
        self.store, self.name, self.column = store, name, column

    def col(self, k: int) -> LinkField:
        """Column k of a block field, as a field of its own (e.g. a table's arrival times)."""
        return LinkField(self.store, self.name, k)

    def _split(self, idx):
        if not isinstance(idx, tuple):
            idx = (idx,)
        r, c, rest = idx[0], (idx[1] if len(idx) > 1 else None), idx[2:]
        if self.column is not None:
            rest = (self.column, *rest)
        return r, c, rest

    def __getitem__(self, idx):
        r, c, rest = self._split(idx)
        st = self.store
        arr = st.array(self.name)
        if c is None or (isinstance(c, slice) and c == slice(None)):
            return self._dense_rows(r)
        s = st.slots(r, c)
        return arr[(s, *rest)] if rest else (arr[s] if np.ndim(s) else arr[int(s)])

    def __setitem__(self, idx, value) -> None:
        r, c, rest = self._split(idx)
        st = self.store
        if isinstance(c, slice) and c == slice(None):  # every pair of row r written so far
            _, s = st.row_slots(int(r))
        else:
            s = st.slots(r, c, create=True)
        arr = st.array(self.name)  # after a possible growth
        arr[(s, *rest)] = value

    def _source(self):
        """(the per-slot array, the default) of this field or of its column."""
        arr, default = self.store._fields[self.name]
        if self.column is None:
            return arr, default
        return arr[:, self.column], (np.asarray(default).ravel()[self.column] if np.ndim(default) else default)

    def dense(self) -> np.ndarray:
        """The whole field as the dense (n, n[, ...]) array it stands for (inspection and tests;
        n x n memory)."""
        st = self.store
        arr, default = self._source()
        out = np.empty((st.n, st.n, *arr.shape[1:]), dtype=arr.dtype)
        out[...] = default
        keys = st.keys[1:st.count]
        out[keys // st.n, keys % st.n] = arr[1:st.count]
        return out

    def _dense_rows(self, r):
        st = self.store
        arr, default = self._source()
        if np.ndim(r) == 0:
            out = np.empty((st.n, *arr.shape[1:]), dtype=arr.dtype)
            out[...] = default
            cols, s = st.row_slots(int(r))
            out[cols] = arr[s]
            return out
        return np.stack([self._dense_rows(int(i)) for i in np.asarray(r).ravel()])
