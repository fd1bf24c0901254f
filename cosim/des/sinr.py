"""The shared channel (``medium.channel = "sinr"``): every transmission on air, and what each receiver got.

A transmission is **registered** when it goes on air (``register``): its
links to every candidate receiver (the k-d tree candidates out to the
interference reach: where an agent's mean power falls ``interference_floor_db``
below the noise floor), and the power each candidate receives:
transmit power - log-distance path loss, + the link's log-normal shadowing
(symmetric, an AR(1) in time with correlation exp(-dt / tau), updated when the
link is used), x a per-packet fading draw (Rayleigh: Exp(1); Nakagami-m:
Gamma(m, 1/m)), x the paper's jamming factor when the link touches an area
(0 when an end is inside one). The same received power is this transmission's
signal at a receiver and its interference there for every packet it overlaps.

A transmission is **resolved** once its airtime is over and every
transmission that overlaps it is known (``resolve(t)``: all those that ended
by t, in order of their end; the engine resolves before any table is read, at
every flooded report's end, and whenever many are waiting). For each candidate
receiver, the airtime [t0, t1) is cut at every start and end of an
overlapping transmission and jammer emission into pieces of constant
interference; on each piece SINR = signal / (noise + the *sum* of the
overlapping powers). The cause, in this order:

- ``half_duplex``: the receiver transmitted during the airtime;
- ``below_sensitivity``: the signal is below ``sensitivity_dbm``;
- ``sinr``: ``reception = "threshold"``: the lowest SINR is below
  ``sinr_threshold_db``; ``"per"``: a draw fails against
  prod_s (1 - BER(SINR_s))^(bits_s) (``cosim.models.radio``); the strongest
  interferer where the SINR was lowest (an agent or a jammer, none when the
  noise alone was too much) is logged;
- ``received`` otherwise; the packet arrives at t1 + distance / c.

Overlap is judged on the senders' clock (a receiver's propagation delays,
microseconds, are not shifted in). What the receiver measures of a received
packet (``receiver.quality``): ``rssi``: q = exp(-c / SINR) with the lowest
SINR and a log-normal error of ``rssi_sigma_db`` (c = beta x this radio's
mean SNR at the paper's r0, so that a noise-limited link measures the
paper's a(r) when the path-loss exponents agree); ``prr`` and ``exact`` as
on the other channels.
"""

from __future__ import annotations

import bisect

import numpy as np

from cosim.models.radio import (dbm_to_mw, mean_rx_dbm, params_from_config, quality_constant, reach_m,
                                success_probability)

from ..config import SPEED_OF_LIGHT_MPS
from .medium import Links, Medium

__all__ = ["SinrMedium", "Transmission", "SINR_COUNTERS"]

#: run.json packet counters of the sinr channel beyond the others': packets, then candidate links by cause
SINR_COUNTERS = ("generated", "dropped_busy", "dropped_queue", "rx_below_sensitivity", "rx_sinr", "rx_half_duplex")


class Transmission:
    """One packet on air: who, when, what it carries, its links and received powers."""

    __slots__ = ("id", "src", "kind", "t_gen", "t0", "t1", "seq", "carried", "report", "g", "power", "on_done")

    def __init__(self, id_, src, kind, t_gen, t0, t1, seq, carried, report, g, power):
        self.id, self.src, self.kind, self.t_gen, self.t0, self.t1 = id_, src, kind, t_gen, t0, t1
        self.seq, self.carried, self.report, self.g, self.power = seq, carried, report, g, power
        self.on_done = None


class SinrMedium(Medium):
    """Candidates, the transmissions on air, their resolution, counters and the packet log."""

    def __init__(self, cfg, sc, motion, rng_channel, rng_delay, rng_log, rng_measure, packets, *, rng_fading,
                 rng_shadow, jammers):
        super().__init__(cfg, sc, motion, rng_channel, rng_delay, rng_log, rng_measure, packets)
        s = cfg.medium.sinr
        self.s = s
        self.params = params_from_config(s)
        self.reach = reach_m(self.params)
        self.noise_mw = float(dbm_to_mw(s.noise_dbm))
        self.sens_mw = float(dbm_to_mw(s.sensitivity_dbm))
        self.thr = float(10.0 ** (s.sinr_threshold_db / 10.0))
        self.bit_rate = cfg.medium.bit_rate_bps
        self.c_quality = quality_constant(sc.channel.beta, self.params, sc.channel.r0_m)
        self.rng_fading, self.rng_shadow = rng_fading, rng_shadow
        self.jammers = jammers
        self.propagation = cfg.medium.propagation_delay
        self.counts.update(dict.fromkeys(SINR_COUNTERS, 0))
        if s.shadowing_sigma_db > 0:  # per link (upper triangle): value (dB) and time of the last draw
            self.shadow = np.zeros((self.n, self.n))
            self.shadow_t = np.full((self.n, self.n), -np.inf)
        self.on_air: list[Transmission] = []  # registered, in start order; kept while they can matter
        self.on_air_t0: list[float] = []  # their starts (nondecreasing: a transmission registers at its start)
        self.max_air = self.airtime(max(cfg.beacon.size_bytes, cfg.sharing.report_bytes))
        self.waiting: list[Transmission] = []  # registered, not resolved
        self.next_id = 0
        self.waiting_carried = 0  # largest jam-point count a waiting beacon carries

    # ------------------------------------------------------------ on air
    def airtime(self, size_bytes: int) -> float:
        return size_bytes * 8.0 / self.bit_rate

    def take_seq(self, i: int) -> int:
        """Agent i's next packet sequence number (every packet it generates has one)."""
        seq = int(self.seq[i])
        self.seq[i] += 1
        return seq

    def register(self, src: int, t0: float, kind: str, size_bytes: int, t_gen: float, seq: int, carried: int = 0,
                 report=None) -> Transmission:
        """Transmission from src on air from t0: its links and received powers."""
        g = self.links(np.array([src]), np.array([t0]))
        r = g.r
        p_dbm = mean_rx_dbm(r, self.params)
        if self.s.shadowing_sigma_db > 0 and len(r):
            p_dbm = p_dbm + self._shadowing(src, g.dst, t0)
        power = dbm_to_mw(p_dbm)
        if self.s.fading == "rayleigh":
            power = power * self.rng_fading.exponential(1.0, len(r))
        elif self.s.fading == "nakagami":
            m = self.s.nakagami_m
            power = power * self.rng_fading.gamma(m, 1.0 / m, len(r))
        power = power * np.where(g.jammed, self.sc.a_factor, 1.0)
        power[g.inside] = 0.0
        tx = Transmission(self.next_id, src, kind, t_gen, t0, t0 + self.airtime(size_bytes), seq, carried, report,
                          g, power)
        self.next_id += 1
        self.on_air.append(tx)
        self.on_air_t0.append(t0)
        self.waiting.append(tx)
        self.waiting_carried = max(self.waiting_carried, carried)
        self.counts["transmissions"] += 1
        if self.jammers is not None and self.jammers.reactive:
            self.jammers.sense(t0, g.q_src[0], self.params.tx_power_dbm)
        return tx

    def _shadowing(self, src: int, dst: np.ndarray, t: float) -> np.ndarray:
        """The links' shadowing at t (dB): an AR(1) step from each link's last value."""
        a, b = np.minimum(src, dst), np.maximum(src, dst)
        sigma, tau = self.s.shadowing_sigma_db, self.s.shadowing_correlation_s
        rho = np.exp(-(t - self.shadow_t[a, b]) / tau)  # 0 for a link never drawn
        x = rho * self.shadow[a, b] + np.sqrt(1.0 - rho * rho) * sigma * self.rng_shadow.standard_normal(len(dst))
        self.shadow[a, b] = x
        self.shadow_t[a, b] = t
        return x

    def power_at(self, tx: Transmission, dst: np.ndarray) -> np.ndarray:
        """tx's received power (mW) at agents dst (0 beyond its candidates, and at its sender)."""
        cand = tx.g.dst
        k = np.searchsorted(cand, dst)
        k = np.minimum(k, max(len(cand) - 1, 0))
        out = np.zeros(len(dst))
        if len(cand):
            hit = cand[k] == dst
            out[hit] = tx.power[k[hit]]
        return out

    def overlapping(self, a: float, b: float) -> list:
        """Registered transmissions on air at some time in [a, b)."""
        lo = bisect.bisect_right(self.on_air_t0, a - self.max_air)
        hi = bisect.bisect_left(self.on_air_t0, b)
        return [tx for tx in self.on_air[lo:hi] if tx.t1 > a]

    def sensed_mw(self, i: int, a: float, b: float) -> float:
        """Energy agent i senses over [a, b): every transmission and emission present in it."""
        q = None
        total = 0.0
        for tx in self.overlapping(a, b):
            if tx.src != i:
                total += float(self.power_at(tx, np.array([i]))[0])
        jm = self.jammers
        if jm is not None:
            for j in range(jm.m):
                if jm.intervals(j, a, b):
                    if q is None:
                        q = self.motion.positions_at(np.array([i]), np.array([a]))
                    total += float(jm.power_at(j, q, a)[0])
        return total

    def transmitting(self, i: int, a: float, b: float) -> bool:
        return any(tx.src == i for tx in self.overlapping(a, b))

    # ------------------------------------------------------------ resolution
    def resolve(self, t: float, deliver) -> None:
        """Resolve every waiting transmission that ended by t, in order of end; ``deliver(tx,
        cause, sinr_db, t_rx, measured, admitted)`` takes each outcome."""
        due = [tx for tx in self.waiting if tx.t1 <= t]
        if not due:
            return
        self.waiting = [tx for tx in self.waiting if tx.t1 > t]
        self.waiting_carried = max((tx.carried for tx in self.waiting), default=0)
        due.sort(key=lambda tx: (tx.t1, tx.id))
        for tx in due:
            self._resolve_one(tx, deliver)
        # keep what a waiting transmission or a channel assessment from now on can still overlap
        horizon = min([t - 1.0] + [w.t0 for w in self.waiting]) - self.max_air
        k = bisect.bisect_left(self.on_air_t0, horizon)  # every one starting before ended before horizon
        if k > 256:
            del self.on_air[:k], self.on_air_t0[:k]

    def _resolve_one(self, tx: Transmission, deliver) -> None:
        g = tx.g
        dst = g.dst
        nd = len(dst)
        t0, t1 = tx.t0, tx.t1
        if not nd:
            return
        ov = [m for m in self.overlapping(t0, t1) if m is not tx]
        hd = np.zeros(nd, bool)
        cuts = [t0, t1]
        rows = []
        srcs = []
        for m in ov:
            hd |= dst == m.src
            rows.append(self.power_at(m, dst))
            srcs.append(m.src)
            cuts += [m.t0, m.t1]
        spans = [(m.t0, m.t1) for m in ov]
        jm = self.jammers
        jam_rows, jam_spans = [], []
        if jm is not None and jm.m and nd:
            qd = self.motion.positions_at(dst, np.full(nd, t0))
            for j in range(jm.m):
                iv = jm.intervals(j, t0, t1)
                if iv:
                    jam_rows.append(jm.power_at(j, qd, t0))
                    jam_spans.append((j, iv))
                    for s, e in iv:
                        cuts += [s, e]
        b = np.unique(np.clip(np.array(cuts), t0, t1))
        b = b[(b >= t0) & (b <= t1)]
        mid = (b[:-1] + b[1:]) / 2.0
        dur = np.diff(b)
        n_s = len(mid)
        contrib = np.array(rows + jam_rows).reshape(-1, nd)  # (interferers, receivers) mW
        act = np.zeros((len(rows) + len(jam_rows), n_s), bool)
        for k, (s, e) in enumerate(spans):
            act[k] = (s <= mid) & (mid < e)
        for k, (_j, iv) in enumerate(jam_spans):
            for s, e in iv:
                act[len(rows) + k] |= (s <= mid) & (mid < e)
        interference = self.noise_mw + act.T.astype(float) @ contrib  # (pieces, receivers)
        sinr = tx.power[None, :] / interference
        worst = np.argmin(sinr, axis=0) if nd else np.zeros(0, np.int64)
        sinr_min = sinr[worst, np.arange(nd)] if nd else np.zeros(0)
        if self.s.reception == "threshold":
            p = (sinr_min >= self.thr).astype(float)
            ok = p > 0
        else:
            p = success_probability(sinr.T, (dur * self.bit_rate)[None, :], self.s.modulation)
            ok = self.rng_channel.random(nd) < p
        weak = tx.power < self.sens_mw
        p = np.where(hd | weak, 0.0, p)
        delivered = ok & ~hd & ~weak
        cause = np.where(hd, "half_duplex", np.where(weak, "below_sensitivity",
                                                      np.where(delivered, "received", "sinr")))
        ia = np.full(nd, np.nan)
        ij = np.full(nd, np.nan)
        failed = np.nonzero(cause == "sinr")[0]
        if len(failed) and len(contrib):
            at_worst = contrib[:, failed] * act[:, worst[failed]]
            k = np.argmax(at_worst, axis=0)
            some = at_worst[k, np.arange(len(failed))] > 0
            agent = some & (k < len(rows))
            ia[failed[agent]] = np.array(srcs, float)[k[agent]]
            jam = some & (k >= len(rows))
            if jam.any():
                ij[failed[jam]] = np.array([j for j, _ in jam_spans], float)[k[jam] - len(rows)]
        with np.errstate(divide="ignore"):
            sinr_db = 10.0 * np.log10(sinr_min)
        t_rx = np.full(nd, np.nan)
        t_rx[delivered] = t1 + (g.r[delivered] / SPEED_OF_LIGHT_MPS if self.propagation else 0.0)
        measured, admitted = self._measure_sinr(tx, delivered, sinr_min)
        self._account(tx, cause, p, delivered, admitted, t_rx, measured, sinr_db, ia, ij)
        deliver(tx, delivered, admitted, t_rx, measured)

    def _measure_sinr(self, tx: Transmission, delivered: np.ndarray, sinr_min: np.ndarray):
        g = tx.g
        if self.quality_model == "rssi":
            true_q = np.exp(-self.c_quality / sinr_min[delivered])
            noise = self.rng_measure.standard_normal(len(true_q))
            measured = true_q ** (10.0 ** (-self.sigma_db * noise / 10.0))
        else:
            measured, upd = self._measure(g, 0, len(g.dst), delivered, tx.kind)
            if upd is not None:
                d_, s_, b, first, bits = upd
                self.prr_last[d_, s_] = b
                self.prr_first[d_, s_] = first
                self.prr_bits[d_, s_] = bits
        admitted = delivered.copy()
        if self.threshold:
            admitted[delivered] = measured >= self.p_t
        return measured, admitted

    def _account(self, tx, cause, p, delivered, admitted, t_rx, measured, sinr_db, ia, ij) -> None:
        g = tx.g
        nd = len(g.dst)
        c = self.counts
        c["candidates"] += nd
        c["delivered"] += int(delivered.sum())
        c["admitted"] += int(admitted.sum())
        c["candidates_in_range"] += int(g.in_range.sum())
        c["delivered_in_range"] += int((delivered & g.in_range).sum())
        for name in ("below_sensitivity", "sinr", "half_duplex"):
            c["rx_" + name] += int(np.count_nonzero(cause == name))
        q = np.full(nd, np.nan)
        q[delivered] = measured
        self._log(tx, g, cause, p, delivered, admitted, t_rx, q, sinr_db, ia, ij)

    def _log(self, tx, g: Links, cause, p, delivered, admitted, t_rx, q, sinr_db, ia, ij) -> None:
        if self.log_mode == "counters" or self.packets is None or not len(g.dst):
            return
        sl = slice(None)
        if self.log_mode == "sampled":
            sl = np.nonzero(self.rng_log.random(len(g.dst)) < self.fraction)[0]
        m = len(g.dst[sl])
        if not m:
            return
        t0 = np.full(m, tx.t0)
        self.packets.append(
            t_tx_s=t0, t_rx_s=t_rx[sl], src=np.full(m, tx.src, np.int32), dst=g.dst[sl].astype(np.int32),
            kind=[tx.kind] * m, seq=np.full(m, tx.seq, np.int64), distance_m=g.r[sl], p_receive=p[sl],
            jammed=g.jammed[sl], inside=g.inside[sl], delivered=delivered[sl], admitted=admitted[sl],
            delay_s=t_rx[sl] - tx.t0, quality_measured=q[sl], t_gen_s=np.full(m, tx.t_gen), cause=cause[sl],
            sinr_db=sinr_db[sl], interferer_agent=ia[sl], interferer_jammer=ij[sl],
        )

    def dropped(self, src: int, t: float, kind: str, t_gen: float, seq: int, cause: str) -> None:
        """A packet that never went on air: counted, and logged once per candidate receiver."""
        self.counts[cause] += 1
        g = self.links(np.array([src]), np.array([t]))
        nd = len(g.dst)
        self.counts["candidates"] += nd
        self.counts["candidates_in_range"] += int(g.in_range.sum())
        nan = np.full(nd, np.nan)
        no = np.zeros(nd, bool)
        tx = Transmission(-1, src, kind, t_gen, t, t, seq, 0, None, g, None)
        self._log(tx, g, np.full(nd, cause), np.zeros(nd), no, no, nan, nan, nan, nan, nan)
