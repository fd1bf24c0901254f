"""Neighbour tables: what every receiver knows of every sender, from received beacons only.

Dense (n, n) arrays, row = receiver, column = sender, with two slots per link:

- the **entry** (what the controller uses): arrival time, send time, the
  position and velocity the beacon carried, and the link quality the
  receiver measured on arrival (``receiver.quality``). Nothing else: no
  entry holds anything the medium knows and the receiver does not;
- the **pending** beacon: one beacon that has been delivered but has not
  arrived yet (its arrival time is in the future), with the same fields and
  the number of jam points the sender knew when it sent it (``carried``).

A beacon always arrives before the same sender's next one (the config
validation checks that every delay is shorter than the beacon period), so one
pending slot per link is enough, and a delivery costs a few array writes
instead of a SimPy event: a pending beacon becomes the entry the first time
the receiver's table is read at or after its arrival (``take_arrived``).

Every write goes through ``write_entries`` / ``write_pending``, which keep a
sorted list of the links written; finding the arrived beacons (``arrived``)
and the valid entries (``valid``) then costs in proportion to the links in
use, not to n^2, and returns links in row-major order, as ``np.nonzero`` over
the dense arrays would. The arrays are allocated with ``np.zeros`` (lazy
pages) and read only for listed links.
"""

from __future__ import annotations

import numpy as np

__all__ = ["NeighbourTables", "table_entries"]

#: fields of an entry, in slot order; a pending beacon has one more, ``carried``
FIELDS = ("t_rx", "t_tx", "x", "y", "vx", "vy", "quality")
N_ENTRY = len(FIELDS)
CARRIED = N_ENTRY  # slot of the carried jam-point count in a pending beacon


class NeighbourTables:
    """Every agent's neighbour table (see the module docstring)."""

    FIELDS = FIELDS

    def __init__(self, n: int):
        self.n = n
        self.entry = np.zeros((n, n, N_ENTRY))
        self.pending = np.zeros((n, n, N_ENTRY + 1))
        self.pending[..., 0] = np.inf  # nothing pending
        # named views of the slots: entry_t_rx, entry_x, ..., pending_t_rx, ..., pending_carried
        for k, name in enumerate(FIELDS):
            setattr(self, f"entry_{name}", self.entry[..., k])
            setattr(self, f"pending_{name}", self.pending[..., k])
        self.pending_carried = self.pending[..., CARRIED]
        #: piggyback: how many of sender j's known points receiver i has already read
        self.jams_read = np.zeros((n, n), dtype=np.int64)
        # per slot kind ("entry", "pending"): the sorted link keys (row x n + column) listed,
        # a flag per link that is listed (or about to be), and keys written since the last look
        self._keys = {"entry": np.zeros(0, np.int64), "pending": np.zeros(0, np.int64)}
        self._listed = {"entry": np.zeros((n, n), bool), "pending": np.zeros((n, n), bool)}
        self._unsorted: dict[str, list] = {"entry": [], "pending": []}
        #: called with t before arrived beacons are looked for (the sinr channel resolves what ended by t)
        self.before_read = None

    # ------------------------------------------------------------ writes
    def write_entries(self, rows: np.ndarray, cols, values) -> None:
        """Set the entries of links (rows, cols) to ``values`` (k, 7)."""
        self.entry[rows, cols] = values
        self._list("entry", rows, cols)

    def write_pending(self, rows: np.ndarray, cols, block) -> None:
        """Set the pending beacons of links (rows, cols) to ``block`` (k, 8)."""
        self.pending[rows, cols] = block
        self._list("pending", rows, cols)

    def move_pending(self, rows: np.ndarray, cols) -> None:
        """Pending beacons of links (rows, cols) become their entries."""
        self.write_entries(rows, cols, self.pending[rows, cols, :N_ENTRY])
        self.pending_t_rx[rows, cols] = np.inf

    # ------------------------------------------------------------ reads
    def arrived(self, t: float):
        """(rows, cols) of the pending beacons that have arrived by t, row-major."""
        if self.before_read is not None:
            self.before_read(t)
        keys, r, c = self._links("pending")
        rx = self.pending_t_rx[r, c]
        due = rx <= t
        self._retain("pending", keys, r, c, ~due & (rx < np.inf))  # still pending
        return r[due], c[due]

    def arrived_at(self, rows, t: float, col=None):
        """(rows, cols) of arrived pending beacons of receivers ``rows`` (from sender ``col``)."""
        if self.before_read is not None:
            self.before_read(t)
        rows = np.atleast_1d(np.asarray(rows))
        if col is None:
            r, c = np.nonzero(self.pending_t_rx[rows] <= t)
            return rows[r], c
        r = rows[self.pending_t_rx[rows, col] <= t]
        return r, np.full(len(r), col)

    def take_arrived(self, r: np.ndarray, c: np.ndarray, with_carried: bool):
        """Move the arrived beacons of links (r, c) into the entries; with ``with_carried``
        returns their (carried counts, arrival times) as they were, else None."""
        out = None
        if with_carried:
            out = self.pending_carried[r, c].astype(np.int64), self.pending_t_rx[r, c].copy()
        self.move_pending(r, c)
        return out

    def valid(self, t: float, timeout: float):
        """(rows, cols) of the entries younger than timeout at t, row-major (times only grow:
        an entry too old now stays too old until it is written again)."""
        keys, r, c = self._links("entry")
        ok = (t - self.entry_t_rx[r, c] < timeout) & (r != c)
        self._retain("entry", keys, r, c, ok)
        return r[ok], c[ok]

    # ------------------------------------------------------------ the link lists
    def _list(self, kind: str, rows: np.ndarray, cols) -> None:
        listed = self._listed[kind]
        fresh = ~listed[rows, cols]
        if fresh.any():
            rows = rows[fresh]
            cols = cols[fresh] if np.ndim(cols) else cols
            listed[rows, cols] = True
            self._unsorted[kind].append(rows * self.n + cols)

    def _links(self, kind: str):
        new = self._unsorted[kind]
        if new:
            keys = np.sort(np.concatenate([self._keys[kind], *new]))
            if len(keys) > 1:  # a link written twice in one call was listed twice: once is enough
                dup = keys[1:] == keys[:-1]
                if dup.any():
                    keys = keys[np.concatenate([[True], ~dup])]
            self._keys[kind] = keys
            self._unsorted[kind] = []
        keys = self._keys[kind]
        return keys, keys // self.n, keys % self.n

    def _retain(self, kind: str, keys, r, c, keep) -> None:
        self._keys[kind] = keys[keep]
        drop = ~keep
        self._listed[kind][r[drop], c[drop]] = False


def table_entries(tables: NeighbourTables, t: float, timeout_s: float, extrapolate: bool):
    """Valid entries of every table at t, row-major:
    (rows, cols, x, y, vx, vy, measured quality, ages); positions moved on with the sent velocity when
    ``extrapolate``."""
    ri, cj = tables.valid(t, timeout_s)
    x, y = tables.entry_x[ri, cj], tables.entry_y[ri, cj]
    vx, vy = tables.entry_vx[ri, cj], tables.entry_vy[ri, cj]
    if extrapolate:
        dt = t - tables.entry_t_tx[ri, cj]
        x = x + vx * dt
        y = y + vy * dt
    return ri, cj, x, y, vx, vy, tables.entry_quality[ri, cj], t - tables.entry_t_rx[ri, cj]
