"""Neighbour tables: what every receiver knows of every sender, from received beacons only.

Per-link state, row = receiver, column = sender, in memory proportional to the links that
ever carried a beacon (``cosim.engines.des.linkstore``: a hash table of (row, column) pairs and one array
per field, read and written like the dense (n, n) arrays they replace), two slots per link:

- the **entry** (what the controller uses): arrival time, send time, the
  position and velocity the beacon carried, and the link quality the
  receiver measured on arrival (``receiver.quality``). Nothing else: no
  entry holds anything the medium knows and the receiver does not (the row
  is as wide as a pending beacon's, 8 numbers, so that a pending beacon
  becomes the entry as one row copy; the last is the count the beacon
  carried, read by no one from the entry);
- the **pending** beacon: one beacon that has been delivered but has not
  arrived yet (its arrival time is in the future), with the same fields and
  the number of jam points the sender knew when it sent it (``carried``).

A beacon always arrives before the same sender's next one (the config
validation checks that every delay is shorter than the beacon period), so one
pending slot per link is enough, and a delivery costs a few array writes
instead of a SimPy event: a pending beacon becomes the entry the first time
the receiver's table is read at or after its arrival (``take_arrived``).

Every write goes through ``write_entries`` / ``write_pending``, which keep a
list of the links written; finding the arrived beacons (``arrived``) and the
valid entries (``valid``) then costs in proportion to the links in use, not to
n^2. ``valid`` returns links in row-major order, as ``np.nonzero`` over dense
arrays would (the controller sums over them in that order); ``arrived`` in no
particular order (every pending beacon is rewritten within a beacon period, so
keeping them sorted cost a sort per control tick; the one reader that needs an
order, the jam points carried, sorts what it reads: ``Piggyback.read_carried``). One
receiver's pending beacons (``arrived_by``, ``informative_arrivals``: agents reading their
tables before they beacon) are found through the link store's index of each row's links, in
proportion to those rows' links.
"""

from __future__ import annotations

import numpy as np

from cosim.engines.des.linkstore import LinkStore, split_keys
from cosim.engines.des.rows import put_col, put_rows, take_col, take_rows

__all__ = ["NeighbourTables", "table_entries", "table_links", "table_altitudes"]

#: fields of an entry, in slot order; a pending beacon has one more, ``carried``
FIELDS = ("t_rx", "t_tx", "x", "y", "vx", "vy", "quality")
N_ENTRY = len(FIELDS)
CARRIED = N_ENTRY  # slot of the carried jam-point count in a pending beacon
Z, VZ = N_ENTRY + 1, N_ENTRY + 2  # slots of the carried altitude and vertical speed (tables with altitude)


class NeighbourTables:
    """Every agent's neighbour table (see the module docstring)."""

    FIELDS = FIELDS

    def __init__(self, n: int, altitude: bool = False):
        self.n = n
        self.store = st = LinkStore(n, row_index=True)  # rows are read on their own (arrived_at)
        # an entry's row has a pending beacon's width (its last field unused): 64-byte rows, and a
        # pending beacon becomes the entry as one row copy; with ``altitude`` (the altitudes
        # matter) two more fields after the carried count: the altitude and the vertical speed
        # the beacon carried (``Z``, ``VZ``)
        self.altitude = altitude
        self.width = N_ENTRY + 1 + (2 if altitude else 0)
        self.entry = st.field("entry", (self.width,))
        pend = np.zeros(self.width)
        pend[0] = np.inf  # nothing pending
        self.pending = st.field("pending", (self.width,), default=pend)
        # named views of the slots: entry_t_rx, entry_x, ..., pending_t_rx, ..., pending_carried
        for k, name in enumerate(FIELDS):
            setattr(self, f"entry_{name}", self.entry.col(k))
            setattr(self, f"pending_{name}", self.pending.col(k))
        self.pending_carried = self.pending.col(CARRIED)
        #: piggyback: how many of sender j's known points receiver i has already read
        self.jams_read = st.field("jams_read", (), np.int64, 0)
        # entries: the sorted link keys (row x n + column) listed and their slots; per slot kind
        # ("entry", "pending"), a flag per link that is listed (or about to be), and the slots
        # listed since the last look (pending slots are only ever kept in such a list)
        self._keys = {"entry": np.zeros(0, np.int64)}
        self._kslots = {"entry": np.zeros(0, np.int64)}
        st.field("listed_entry", (), bool, False)
        st.field("listed_pending", (), bool, False)
        st.field("stamp", (), np.int64, 0)  # scratch: finds each slot's last copy in a list
        self._unsorted: dict[str, list] = {"entry": [], "pending": []}
        #: called with t before arrived beacons are looked for (the sinr channel resolves what ended by t)
        self.before_read = None
        st.on_reorder(self._renumber)

    def resolve_before_reads(self, resolve) -> None:
        """``resolve(t)`` is called before arrived beacons are looked for at t (the shared
        channel's radio: what ended by t is resolved first); set once, by ``SinrRadio.connect``."""
        self.before_read = resolve

    @property
    def nbytes(self) -> int:
        """Bytes held for the links (the hash table and every per-link field)."""
        return self.store.nbytes

    # ------------------------------------------------------------ writes
    def slots(self, rows, cols) -> np.ndarray:
        """The slots of links (rows, cols), made for links never written (callers that know them
        pass ``slots=`` to the methods below and save the look-up)."""
        return self.store.slots(rows, cols, create=True)

    def write_entries(self, rows: np.ndarray, cols, values, slots=None) -> None:
        """Set the entries of links (rows, cols) to ``values``: (k, 7), or pending-beacon rows
        (k, 8) copied whole (the entry's unused last field takes their carried count)."""
        s = self.store.slots(rows, cols, create=True) if slots is None else slots
        entry = self.store.array("entry")
        if values.ndim == 2 and values.shape[1] == N_ENTRY:
            entry[s, :N_ENTRY] = values
        else:
            put_rows(entry, s, values)
        self._list("entry", s)

    def write_pending(self, rows: np.ndarray, cols, block, slots=None) -> None:
        """Set the pending beacons of links (rows, cols) to ``block`` (k, 8)."""
        s = self.store.slots(rows, cols, create=True) if slots is None else slots
        put_rows(self.store.array("pending"), s, block)
        self._list("pending", s)

    def move_pending(self, rows: np.ndarray, cols, slots=None, taken=None) -> None:
        """Pending beacons of links (rows, cols) become their entries (``taken``: their pending
        rows, when the caller has gathered them already)."""
        s = self.store.slots(rows, cols, create=True) if slots is None else slots
        pend = self.store.array("pending")
        put_rows(self.store.array("entry"), s, take_rows(pend, s) if taken is None else taken)
        put_col(pend, s, 0, np.inf)
        self._list("entry", s)

    # ------------------------------------------------------------ reads
    def arrived(self, t: float, with_slots: bool = False):
        """(rows, cols[, slots]) of the pending beacons that have arrived by t, each once, in no
        particular order."""
        if self.before_read is not None:
            self.before_read(t)
        listed = self._unsorted["pending"]
        s = np.concatenate(listed) if listed else np.zeros(0, np.int64)
        if len(s):  # a link written twice since the last look is listed twice: once is enough
            stamp = self.store.array("stamp")
            k = np.arange(len(s))
            stamp[s] = k
            s = s[stamp[s] == k]
        rx = take_col(self.store.array("pending"), s, 0)
        due = rx <= t
        still = ~due & (rx < np.inf)
        self._unsorted["pending"] = [s[still]]
        self.store.array("listed_pending")[s[~still]] = False
        s = s[due]
        keys = self.store.keys[s]
        r, c = split_keys(keys, self.n)
        return (r, c, s) if with_slots else (r, c)

    def arrived_at(self, rows, t: float, col: int, with_slots: bool = False):
        """(rows, cols[, slots]) of arrived pending beacons of receivers ``rows`` from sender ``col``."""
        if self.before_read is not None:
            self.before_read(t)
        rows = np.atleast_1d(np.asarray(rows))
        s = self.store.slots(rows, col)
        due = take_col(self.store.array("pending"), s, 0) <= t
        r = rows[due]
        return (r, np.full(len(r), col), s[due]) if with_slots else (r, np.full(len(r), col))

    def arrived_by(self, rows: np.ndarray, ts: np.ndarray):
        """(rows, cols, slots) of the arrived pending beacons of receivers ``rows``, each by its
        own time ``ts`` (by row as given, then column), and all the rows' slots with each row's
        count, (slots, counts), as ``informative_arrivals`` takes them."""
        if self.before_read is not None:
            self.before_read(float(np.max(ts)))
        c, s, cnt = self.store.rows_slots(rows)
        rep = np.repeat(rows, cnt)
        due = take_col(self.store.array("pending"), s, 0) <= np.repeat(ts, cnt)
        return rep[due], c[due], s[due], (s, cnt)

    def informative_arrivals(self, row_slots) -> np.ndarray:
        """The earliest arrival of a pending beacon to each row carrying points it has not read
        (inf: none), from the (slots, counts) ``arrived_by`` gave (the slots of a row do not
        change while it is read)."""
        s, cnt = row_slots
        pend = self.store.array("pending")
        t = np.where(take_col(pend, s, CARRIED) > self.store.array("jams_read")[s], take_col(pend, s, 0), np.inf)
        out = np.full(len(cnt), np.inf)
        some = cnt > 0
        if some.any():
            out[some] = np.minimum.reduceat(t, (np.cumsum(cnt) - cnt)[some])
        return out

    def take_arrived(self, r: np.ndarray, c: np.ndarray, with_carried: bool, slots=None):
        """Move the arrived beacons of links (r, c) into the entries; with ``with_carried``
        returns their (carried counts, arrival times) as they were, else None."""
        s = self.store.slots(r, c, create=True) if slots is None else slots
        if not with_carried:
            self.move_pending(r, c, slots=s)
            return None
        rows = take_rows(self.store.array("pending"), s)
        self.move_pending(r, c, slots=s, taken=rows)
        return rows[:, CARRIED].astype(np.int64), rows[:, 0]

    def valid(self, t: float, timeout: float, with_slots: bool = False):
        """(rows, cols[, slots]) of the entries younger than timeout at t, row-major (times only
        grow: an entry too old now stays too old until it is written again)."""
        keys, r, c, s = self._links("entry")
        ok = (t - take_col(self.store.array("entry"), s, 0) < timeout) & (r != c)
        self._retain("entry", keys, s, ok)
        return (r[ok], c[ok], s[ok]) if with_slots else (r[ok], c[ok])

    def _renumber(self, new_of_old: np.ndarray) -> None:
        """The store renumbered its slots: so do the lists of links (their orders stay)."""
        self._kslots = {k: new_of_old[v] for k, v in self._kslots.items()}
        self._unsorted = {k: [new_of_old[a] for a in v] for k, v in self._unsorted.items()}

    # ------------------------------------------------------------ the link lists
    def _list(self, kind: str, slots: np.ndarray) -> None:
        listed = self.store.array(f"listed_{kind}")
        slots = np.atleast_1d(slots)
        fresh = ~listed[slots]
        if fresh.any():
            s = slots[fresh]
            listed[s] = True
            self._unsorted[kind].append(s)

    def _links(self, kind: str):
        new = self._unsorted[kind]
        if new:
            # links listed since the last look (a link written twice in one call was listed twice:
            # once is enough), merged into the sorted list (none of them is in it)
            add = np.sort(np.concatenate(new))
            if len(add) > 1:
                add = add[np.concatenate([[True], add[1:] != add[:-1]])]
            k_add = self.store.keys[add]
            o = np.argsort(k_add)
            k_add, add = k_add[o], add[o]
            at = np.searchsorted(self._keys[kind], k_add)
            self._keys[kind] = np.insert(self._keys[kind], at, k_add)
            self._kslots[kind] = np.insert(self._kslots[kind], at, add)
            self._unsorted[kind] = []
        keys = self._keys[kind]
        return keys, *split_keys(keys, self.n), self._kslots[kind]

    def _retain(self, kind: str, keys, slots, keep) -> None:
        self._keys[kind] = keys[keep]
        self._kslots[kind] = slots[keep]
        self.store.array(f"listed_{kind}")[slots[~keep]] = False


def table_links(tables: NeighbourTables, t: float, timeout_s: float, extrapolate: bool):
    """Valid entries of every table at t, row-major: (rows, cols, positions (k, 2), velocities
    (k, 2), measured quality, ages); positions moved on with the sent velocity when
    ``extrapolate``. The arrays are views of one gather of the entries' rows (no copy per field)."""
    ri, cj, s = tables.valid(t, timeout_s, with_slots=True)
    e = take_rows(tables.store.array("entry"), s)
    pos, vel = e[:, 2:4], e[:, 4:6]
    if extrapolate:
        pos = pos + vel * (t - e[:, 1])[:, None]
    return ri, cj, pos, vel, e[:, 6], t - e[:, 0]


def table_altitudes(tables: NeighbourTables, t: float, timeout_s: float, extrapolate: bool):
    """The altitudes the valid entries' beacons carried, in ``table_links``' order (moved on with
    the carried vertical speed when ``extrapolate``); None for tables without altitudes."""
    if not tables.altitude:
        return None
    _, _, s = tables.valid(t, timeout_s, with_slots=True)
    e = take_rows(tables.store.array("entry"), s)
    z = e[:, Z]
    return z + e[:, VZ] * (t - e[:, 1]) if extrapolate else z.copy()


def table_entries(tables: NeighbourTables, t: float, timeout_s: float, extrapolate: bool):
    """``table_links`` with each coordinate apart: (rows, cols, x, y, vx, vy, measured quality,
    ages)."""
    ri, cj, pos, vel, quality, age = table_links(tables, t, timeout_s, extrapolate)
    return ri, cj, pos[:, 0], pos[:, 1], vel[:, 0], vel[:, 1], quality, age
