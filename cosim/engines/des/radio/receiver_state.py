"""Each radio's receiver on the shared channel: one frame at a time (docs/radio.md, "One frame
at a time").

When a frame starts, each of its candidate receivers is deaf (transmitting, or within the
turnaround after its own frame), busy (locked onto another frame; with ``capture =
"preamble"`` a frame ``capture_db`` stronger may take the lock during that frame's preamble),
or idle, when it locks onto the frame if the SINR at its start (over the frames then on air and
the jammers then emitting) reaches ``sync_sinr_db`` and its power the sensitivity. A radio that
starts transmitting drops the frame it was receiving. The medium judges only the locked frame by
its SINR; ``carrier`` answers a CCA's carrier sense.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ReceiverStates"]


class ReceiverStates:
    """The receivers of n radios: locked until ``busy_until`` onto ``lock_tx`` (from ``lock_t0``,
    at a power of ``lock_mw``), transmitting until ``tx_until``."""

    def __init__(self, n: int, s, turnaround_s: float, noise_mw: float, sens_mw: float):
        self.sync_thr = float(10.0 ** (s.sync_sinr_db / 10.0))
        self.capture = s.capture == "preamble"
        self.capture_x = float(10.0 ** (s.capture_db / 10.0))
        self.preamble_s = s.preamble_s
        self.turnaround_s = turnaround_s
        self.noise_mw, self.sens_mw = noise_mw, sens_mw
        self.busy_until = np.full(n, -np.inf)
        self.lock_t0 = np.full(n, -np.inf)
        self.lock_mw = np.zeros(n)
        self.lock_tx: list = [None] * n
        self.tx_until = np.full(n, -np.inf)

    def start(self, tx, on_air: list, jammers) -> None:
        """``tx`` starts (before it joins ``on_air``, the frames then on air): each candidate
        receiver's state, as ``tx.locked``, ``tx.busy`` and ``tx.deaf`` per link."""
        g, t0, src = tx.g, tx.t0, tx.src
        self.busy_until[src] = -np.inf  # a sender stops receiving
        self.tx_until[src] = tx.t1
        dst, pw = g.dst, tx.power
        deaf = self.tx_until[dst] + self.turnaround_s > t0
        busy = ~deaf & (self.busy_until[dst] > t0)
        interference = np.full(len(dst), self.noise_mw)
        for m in on_air:
            if len(m.g.dst):
                k = np.minimum(np.searchsorted(m.g.dst, dst), len(m.g.dst) - 1)
                hit = m.g.dst[k] == dst
                interference[hit] += m.power[k[hit]]
        if jammers is not None and jammers.m and len(dst):
            for j in range(jammers.m):
                if jammers.emitting(j, t0):
                    interference += jammers.power_at(j, g.q_dst, t0, g.z_dst)
        sync = (pw >= self.sens_mw) & (pw >= self.sync_thr * interference) & (pw > 0)
        if self.capture and busy.any():
            take = busy & sync & (self.lock_t0[dst] + self.preamble_s > t0) & (pw >= self.capture_x * self.lock_mw[dst])
            for i in dst[take].tolist():  # the old frame loses this receiver
                old = self.lock_tx[i]
                at = int(np.searchsorted(old.g.dst, i))
                old.locked[at], old.busy[at] = False, True
            busy &= ~take
        locked = ~deaf & ~busy & sync
        ri = dst[locked]
        self.busy_until[ri], self.lock_t0[ri], self.lock_mw[ri] = tx.t1, t0, pw[locked]
        for i in ri.tolist():
            self.lock_tx[i] = tx
        tx.locked, tx.busy, tx.deaf = locked, busy, deaf

    def carrier(self, i: int, a: float, b: float) -> bool:
        """Radio i was receiving a frame (locked onto one) at some time in [a, b)."""
        return bool(self.lock_t0[i] < b and self.busy_until[i] > a)
