"""A reference for the shared channel's batched resolution: every transmission resolved on its
own, with plain per-transmission arrays (the code before batching). tests/equivalence/test_sinr_batching.py
runs both on congested channels and compares every packet's SINR, cause and interferer."""

import numpy as np

from cosim.config import SPEED_OF_LIGHT_MPS
from cosim.engines.des.engine import DesEngine
from cosim.engines.des.radio.sinr import SinrMedium, Transmission
from cosim.models.radio import success_probability


class OneAtATimeMedium(SinrMedium):
    def _resolve_batch(self, due, deliver) -> None:
        for tx in due:
            self._resolve_one(tx, deliver)

    def _resolve_one(self, tx: Transmission, deliver) -> None:
        g = tx.g
        dst = g.dst
        nd = len(dst)
        t0, t1 = tx.t0, tx.t1
        if not nd:
            return
        ov = [m for m in self.overlapping(t0, t1) if m is not tx]
        n_ov = len(ov)
        cuts = [t0, t1]
        if n_ov:
            srcs = np.fromiter((m.src for m in ov), np.int64, n_ov)
            starts = np.fromiter((m.t0 for m in ov), float, n_ov)
            ends = np.fromiter((m.t1 for m in ov), float, n_ov)
            hd = np.isin(dst, srcs)
            # every overlapping transmission's power at each receiver, by one sorted lookup
            n = self.n
            keys = np.concatenate([m.g.dst + k * n for k, m in enumerate(ov)])
            pows = np.concatenate([m.power for m in ov])
            query = (np.arange(n_ov)[:, None] * n + dst[None, :]).ravel()
            at = np.minimum(np.searchsorted(keys, query), max(len(keys) - 1, 0))
            rows = np.where(keys[at] == query, pows[at], 0.0).reshape(n_ov, nd) if len(keys) else np.zeros((n_ov, nd))
            cuts += starts.tolist() + ends.tolist()
        else:
            srcs, starts, ends = np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
            hd = np.zeros(nd, bool)
            rows = np.zeros((0, nd))
        jm = self.jammers
        jam_ids, jam_iv = [], []
        if jm is not None and jm.m:
            for j in range(jm.m):
                iv = jm.intervals(j, t0, t1)
                if iv:
                    jam_ids.append(j)
                    jam_iv.append(iv)
                    for a, b in iv:
                        cuts += [a, b]
        b = np.unique(np.clip(np.array(cuts), t0, t1))
        mid = (b[:-1] + b[1:]) / 2.0
        dur = np.diff(b)
        act = (starts[:, None] <= mid[None, :]) & (mid[None, :] < ends[:, None])
        if jam_ids:
            qd = g.q_dst
            rows = np.vstack([rows] + [jm.power_at(j, qd, t0)[None, :] for j in jam_ids])
            jact = np.zeros((len(jam_ids), len(mid)), bool)
            for k, iv in enumerate(jam_iv):
                for a, e in iv:
                    jact[k] |= (a <= mid) & (mid < e)
            act = np.vstack([act, jact])
        interference = (
            self.noise_mw + act.T.astype(float) @ rows if len(rows) else np.full((len(mid), nd), self.noise_mw)
        )
        sinr = tx.power[None, :] / interference  # (pieces, receivers)
        cols = np.arange(nd)
        worst = np.argmin(sinr, axis=0)
        sinr_min = sinr[worst, cols]
        hd = hd | tx.deaf  # the receiver's state at the frame's start (ReceiverStates.start, at registration)
        weak = tx.power < self.sens_mw
        busy = ~hd & ~weak & tx.busy
        live = ~hd & ~weak & tx.locked  # the receivers whose outcome the SINR decides
        p = np.zeros(nd)
        delivered = np.zeros(nd, bool)
        if self.s.reception == "threshold":
            p[live] = (sinr_min[live] >= self.thr).astype(float)
            delivered = p > 0
        elif live.any():
            p[live] = success_probability(sinr[:, live].T, (dur * self.bit_rate)[None, :], self.s.modulation)
            delivered[live] = self.rng_channel.random(int(live.sum())) < p[live]
        cause = np.where(hd, "half_duplex", np.where(weak, "below_sensitivity", np.where(
            busy, "receiver_busy", np.where(delivered, "received", "sinr"))))
        ia = np.full(nd, np.nan)
        ij = np.full(nd, np.nan)
        failed = np.nonzero(~hd & ~weak & ~busy & ~delivered)[0]
        if len(failed) and len(rows):
            at_worst = rows[:, failed] * act[:, worst[failed]]
            k = np.argmax(at_worst, axis=0)
            some = at_worst[k, np.arange(len(failed))] > 0
            agent = some & (k < n_ov)
            ia[failed[agent]] = srcs[k[agent]]
            jam = some & (k >= n_ov)
            if jam.any():
                ij[failed[jam]] = np.array(jam_ids, float)[k[jam] - n_ov]
        with np.errstate(divide="ignore"):
            sinr_db = 10.0 * np.log10(sinr_min)
        t_rx = np.full(nd, np.nan)
        t_rx[delivered] = t1 + (g.r[delivered] / SPEED_OF_LIGHT_MPS if self.propagation else 0.0)
        measured, admitted = self._measure_sinr(tx, delivered, sinr_min)
        self._account(tx, cause, p, delivered, admitted, t_rx, measured, sinr_db, ia, ij)
        deliver(tx, delivered, admitted, t_rx, measured)

    def _account(self, tx, cause, p, delivered, admitted, t_rx, measured, sinr_db, ia, ij) -> None:
        """Count and log one transmission's links (the engine counts and logs a whole batch at
        once, ``SinrMedium._account_batch``; this is the per-transmission form it replaced)."""
        g = tx.g
        nd = len(g.dst)
        c = self.counts
        c["candidates"] += nd
        c["delivered"] += int(delivered.sum())
        c["admitted"] += int(admitted.sum())
        c["candidates_in_range"] += int(g.in_range.sum())
        c["delivered_in_range"] += int((delivered & g.in_range).sum())
        for name in ("below_sensitivity", "sinr", "half_duplex", "receiver_busy"):
            c["rx_" + name] += int(np.count_nonzero(cause == name))
        q = np.full(nd, np.nan)
        q[delivered] = measured
        self._log(tx, g, cause, p, delivered, admitted, t_rx, q, sinr_db, ia, ij)


class OneAtATimeEngine(DesEngine):
    def __init__(self, cfg, sc, rec, mission=None):
        super().__init__(cfg, sc, rec, mission)
        self.medium.__class__ = OneAtATimeMedium
