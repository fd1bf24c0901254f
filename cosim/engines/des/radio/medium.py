"""The medium: who can hear whom, and what happens to each packet on each link.

For a batch of transmissions (a window of beacons, or one flooded report) it
computes, for every (transmission, candidate receiver) link at once:
distance, a(r), the jamming factor (a_factor when the link touches an active
area, 0 when either end is inside one), the reception probability of the
configured channel (``paper``: a x factor, one Bernoulli draw each;
``ideal``: delivered exactly when a x factor >= P_T, zero delay;
``unit_disk``: the factor within the range), then draws delivery, the delay
of each delivered packet (latency + airtime + distance / c + jitter), the
packet-log sample, what the receiver measures of each delivered packet
(``receiver.quality``), and admission (``receiver.admission = "threshold"``:
only packets whose *measured* quality is >= P_T). It counts every candidate
and writes the packet log into the sink it was given.

The receiver's measurement (the only link quality an agent ever knows):

- ``exact``: the true a x jamming factor at the transmission instant (an
  oracle: no radio reports this; kept for the equivalence with lockstep);
- ``rssi``: the quality the receiver's measured signal-to-noise ratio gives.
  The paper's a(r) = exp(-beta (r/r0)^v) is exp(-c / SNR) for a mean SNR
  falling as r^-v, and a jammer's factor lowers it the same way; an SNR (an
  RSSI/LQI report) measured with a log-normal error X ~ N(0, rssi_error_db)
  dB gives q^(10^(-X/10)) for a true quality q (0 and 1 stay 0 and 1);
- ``prr``: the fraction of the sender's beacons the receiver heard among the
  last ``prr_window`` beacon numbers (the sender numbers its beacons; the
  receiver keeps a bit per number), counted from the first one it heard.

The draws of a batch are taken link by link in the batch's order from the
run's named streams (channel, delay, log), so splitting a batch changes no
draw.

Candidates (``rebuild``): every agent that can come within reach before the
next rebuild (a k-d tree over all positions, margin 2 x speed bound x
topology period); the reach is where a(r) falls to ``candidate_p_min``
(paper), the range R (ideal) or the unit-disk range.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from cosim.config import SPEED_OF_LIGHT_MPS, RunConfig
from cosim.engines.des.linkstore import split_keys
from cosim.engines.des.motion import Motion
from cosim.engines.des.radio.channels import make_channel
from cosim.engines.des.radio.receivers import make_receiver
from cosim.engines.scenario import Scenario
from cosim.models.channel import communication_range, reception_probability
from cosim.models.geometry import Prism

__all__ = ["Medium", "Links", "Draws", "PACKET_COUNTERS"]

PACKET_COUNTERS = ("transmissions", "candidates", "delivered", "admitted", "candidates_in_range",
                   "delivered_in_range")


@dataclass
class Links:
    """Every (transmission, candidate) link of a batch, transmission by transmission, candidates
    ascending. Per transmission b: ``srcs[b]``, ``ts[b]``, sender position ``q_src[b]`` and
    velocity ``v_src[b]``, its links ``off[b]:off[b+1]``. Per link: ``tx`` (transmission index),
    ``src``, ``dst``, ``t``, ``r`` (m), ``jammed``, ``inside``, ``quality`` (a x factor),
    ``p`` (reception probability), ``in_range`` (r <= R)."""

    srcs: np.ndarray
    ts: np.ndarray
    q_src: np.ndarray
    v_src: np.ndarray
    off: np.ndarray
    tx: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    t: np.ndarray
    r: np.ndarray
    jammed: np.ndarray
    inside: np.ndarray
    quality: np.ndarray
    p: np.ndarray
    in_range: np.ndarray
    beacon_no: np.ndarray | None = None  # per transmission: the sender's beacon number (beacons)
    q_dst: np.ndarray | None = None  # per link: the receiver's position at the transmission's time
    slot: np.ndarray | None = None  # per link: its slot in the neighbour tables (``Medium.link_store``)
    # when the altitudes matter: per transmission the sender's altitude and vertical speed, per link
    # the receiver's altitude (``r`` is then the 3-D distance)
    z_src: np.ndarray | None = None
    vz_src: np.ndarray | None = None
    z_dst: np.ndarray | None = None


@dataclass
class Draws:
    """The outcome of links l0..l1-1: ``delivered``, ``delay`` (s, delivered links only, in
    order), ``measured`` (the receiver's measured quality, delivered links only),
    ``logged`` (sampled packet log: which links are kept; None: all), ``admitted``, and the
    reception-ratio state the links leave behind (applied when they are committed)."""

    delivered: np.ndarray
    delay: np.ndarray
    measured: np.ndarray
    logged: np.ndarray | None
    admitted: np.ndarray
    prr_update: tuple | None = None


class Medium:
    """Loss, jamming and delay of every packet; candidates; counters and the packet log."""

    def __init__(self, cfg: RunConfig, sc: Scenario, motion: Motion, rng_channel, rng_delay, rng_log,
                 rng_measure, packets=None, link_store=None):
        self.md = md = cfg.medium
        self.sc = sc
        self.motion = motion
        self.n = cfg.n_agents
        self.rng_channel, self.rng_delay, self.rng_log = rng_channel, rng_delay, rng_log
        self.rng_measure = rng_measure
        self._streams = (rng_channel, rng_delay, rng_log, rng_measure)
        #: what a receiver measures of a delivered packet (cosim/engines/des/radio/receivers.py)
        self.receiver = make_receiver(cfg.receiver, self.n, rng_measure)
        if hasattr(self.receiver, "period"):  # prr: a silence of one period skips one beacon number
            self.receiver.period = cfg.beacon.period_s
        self.beacon_no = np.zeros(self.n, dtype=np.int64)  # each sender's next beacon number
        #: the neighbour tables' store: candidate links carry their table slots (None: no slots)
        self.link_store = link_store
        self.cand_key = self.cand_slot = None
        self.packets = packets  # the packet log's writer (append(**columns)), or None
        p = sc.channel
        self.comm_range = communication_range(p)
        #: the channel kind (cosim/engines/des/radio/channels.py): reach, link probability, draw
        self.channel = make_channel(md, p)
        self.reach = self.channel.reach_m()  # farther receivers cannot matter
        self.p_t = p.p_t
        self.threshold = cfg.receiver.admission == "threshold"
        self.jitter = md.jitter == "uniform" and md.jitter_max_s > 0
        self.log_mode = cfg.logging.packets
        self.fraction = cfg.logging.packet_sample_fraction
        self.fixed_delay = {"beacon": self._fixed(cfg.beacon.size_bytes), "jam": self._fixed(cfg.sharing.report_bytes)}
        self.beacon_size = cfg.beacon.size_bytes
        self.frame_bytes = {"beacon": cfg.beacon.size_bytes + cfg.medium.overhead_bytes,
                            "jam": cfg.sharing.report_bytes + cfg.medium.overhead_bytes}
        #: every delay is exactly 0 (ideal channel, or no latency, airtime, propagation, jitter)
        self.no_delay = not self.channel.delays or (
            self.fixed_delay["beacon"] == 0.0 and not md.propagation_delay and not self.jitter)
        self.boxes = [area.bbox() for area in sc.areas]
        self.windows = sc.windows or [(-np.inf, np.inf)] * len(sc.areas)
        self.motions = sc.motions or (None,) * len(sc.areas)
        self.counts = dict.fromkeys(PACKET_COUNTERS, 0)
        self.seq = np.zeros(self.n, dtype=np.int64)  # each sender's next packet sequence number
        self.speed_bound = np.inf
        self.cand_len = np.zeros(self.n, dtype=np.int64)

    def _fixed(self, size: int) -> float:
        if not self.md.airtime:
            return self.md.latency_s
        return self.md.latency_s + size * 8.0 / self.md.bit_rate_bps

    # ------------------------------------------------------------ candidates
    def rebuild(self, t: float) -> None:
        """Candidate lists at t: every agent that can come within reach before the next rebuild.

        Built with a margin of 2 x speed bound x topology period; a tick that sets a
        speed above the bound triggers an immediate rebuild.
        """
        n = self.n
        q = self.motion.positions(t)
        vmax = float(self.motion.speeds().max()) if n else 0.0
        self.speed_bound = max(2.0 * vmax, 1.0)
        radius = self.reach + 2.0 * self.speed_bound * self.md.topology_period_s
        # every pair within radius (the same squared-distance test as a ball query per agent)
        pairs = cKDTree(q).query_pairs(radius, output_type="ndarray").astype(np.int64).reshape(-1, 2)
        # as CSR (ptr, idx): agent i's candidates, ascending, are idx[ptr[i]:ptr[i + 1]]
        key = np.sort(np.concatenate([pairs[:, 0] * n + pairs[:, 1], pairs[:, 1] * n + pairs[:, 0]]))
        rows, self.cand_idx = split_keys(key, n)
        self.cand_len = np.bincount(rows, minlength=n)
        self.cand_ptr = np.concatenate([[0], np.cumsum(self.cand_len)])
        if self.link_store is not None:  # each candidate link's slot in the tables (row: receiver)
            self.cand_slot = self._slots_of(key)
            self._keep_slots_in_order()
        self.cand_key = key

    #: renumber the tables' slots once more than this fraction of candidate links is out of order
    REORDER_AT = 0.25

    def _keep_slots_in_order(self) -> None:
        """Keep the tables' slots of the candidate links in candidate order (sender, receiver).

        A beacon's links are read and written together, so their table rows are best side by side;
        new links take new slots at the end, and as the swarm moves the candidates' slots scatter
        (20 s into the 1000-agent swarm, 61% of a sender's consecutive links were no longer in
        consecutive slots, and gathering its rows cost 15-42 ns a row instead of 6-7). Once the
        fraction out of order passes ``REORDER_AT`` the store renumbers its slots (which changes
        nothing a link reads or writes). Not on the sinr channel: a transmission still in the air
        holds its links' slots."""
        cs = self.cand_slot
        if self.channel.shared or len(cs) < 2:
            return
        if np.count_nonzero(np.diff(cs) != 1) <= self.REORDER_AT * (len(cs) - 1):
            return
        self.cand_slot = self.link_store.reorder(cs)[cs]

    def _slots_of(self, key: np.ndarray) -> np.ndarray:
        """Slots of candidate links ``key`` (sender x n + receiver, sorted): those of the last
        rebuild's candidates by a sorted search, the others from the link store."""
        n = self.n
        old, old_slot = self.cand_key, self.cand_slot
        slot = np.zeros(len(key), dtype=np.int64)
        miss = np.ones(len(key), bool)
        if old is not None and len(old) and len(key):
            at = np.minimum(np.searchsorted(old, key), len(old) - 1)
            hit = old[at] == key
            slot[hit] = old_slot[at[hit]]
            miss = ~hit
        if miss.any():
            k = key[miss]
            rows, cols = split_keys(k, n)
            slot[miss] = self.link_store.slots(cols, rows, create=True)
        return slot

    def candidates(self, i: int) -> np.ndarray:
        return self.cand_idx[self.cand_ptr[i]: self.cand_ptr[i + 1]]

    def candidate_graph(self):
        """The candidate graph as networkx (for inspection and tests)."""
        import networkx as nx

        g = nx.Graph()
        g.add_nodes_from(range(self.n))
        for i in range(self.n):
            g.add_edges_from((i, int(j)) for j in self.candidates(i) if j > i)
        return g

    def sent_bytes(self) -> np.ndarray:
        """Bytes each agent has put on air so far (every packet at the beacon's size: links, not frames)."""
        return self.seq * self.beacon_size

    # ------------------------------------------------------------ a batch of transmissions
    def next_seqs(self, srcs: np.ndarray, beacon: bool = False) -> np.ndarray:
        """Sequence numbers of one packet from each of ``srcs`` (distinct senders); a beacon
        also takes the sender's next beacon number."""
        seqs = self.seq[srcs].copy()
        self.seq[srcs] += 1
        if beacon:
            self.beacon_no[srcs] += 1
        self.counts["transmissions"] += len(srcs)
        return seqs

    def links(self, srcs: np.ndarray, ts: np.ndarray) -> Links:
        """Every (transmission, candidate) link of transmissions from ``srcs`` at times ``ts``
        (time order, each sender at most once): geometry, jamming and probabilities at each
        transmission's own time."""
        sc, mo = self.sc, self.motion
        nb = len(srcs)
        lens = self.cand_len[srcs]
        if nb == 1:  # one sender (every transmission on the shared channel): its candidates are a slice
            p0 = int(self.cand_ptr[srcs[0]])
            k = int(lens[0])
            off = np.array([0, k], dtype=np.int64)
            tx = np.zeros(k, dtype=np.int64)
            dst = self.cand_idx[p0: p0 + k].copy()
            slot = self.cand_slot[p0: p0 + k].copy() if self.link_store is not None else None
            t = np.full(k, ts[0])
        else:
            off = np.zeros(nb + 1, dtype=np.int64)
            np.cumsum(lens, out=off[1:])
            k = int(off[-1])
            tx = np.repeat(np.arange(nb), lens)
            at = np.repeat(self.cand_ptr[srcs] - off[:-1], lens) + np.arange(k)
            dst = self.cand_idx[at]
            slot = self.cand_slot[at] if self.link_store is not None else None
            t = ts[tx]
        xs, ys = mo.positions_at_xy(srcs, ts)
        qs = np.stack([xs, ys], -1)
        xc, yc = mo.positions_at_xy(dst, t)
        # the receivers' positions as (k, 2): for the shared channel only (the areas' tests take
        # the rows they test)
        qc = np.stack([xc, yc], -1) if self.channel.shared else None
        r = np.hypot(xc - xs[tx], yc - ys[tx])
        alt = getattr(mo, "alt", None)
        zs = vzs = zc = None
        if alt is not None and alt.matters:
            zs, vzs, zc = alt.at(srcs, ts), alt.speeds_at(srcs, ts), alt.at(dst, t)
            r = np.hypot(r, zc - zs[tx])
        a = reception_probability(r, sc.channel)
        touch, inside, jam = self._jamming(ts, xs, ys, xc, yc, r, tx, off, lens, zs, zc)
        if jam:
            factor = np.where(touch, sc.a_factor, 1.0)
            factor[inside] = 0.0
            lq = a * factor
        else:  # a factor of 1 everywhere: the same numbers without the products
            factor, lq = None, a
        p = self.channel.probability(r, lq, factor)
        return Links(srcs=srcs, ts=ts, q_src=qs, v_src=mo.velocities(srcs), off=off, tx=tx, src=srcs[tx],
                     dst=dst, t=t, r=r, jammed=touch | inside, inside=inside, quality=lq, p=p,
                     in_range=r <= self.comm_range, beacon_no=self.beacon_no[srcs].copy(), q_dst=qc, slot=slot,
                     z_src=zs, vz_src=vzs, z_dst=zc)

    def _jamming(self, ts, xs, ys, xc, yc, r, tx, off, lens, zs=None, zc=None):
        """(each link touches an area, each link has an end inside one, some link may touch one):
        every area that is on at each transmission's time, where it is then, tested only on the
        transmissions whose longest link could reach its box."""
        sc = self.sc
        k, nb = len(r), len(ts)
        touch = np.zeros(k, bool)
        inside = np.zeros(k, bool)
        jam = False  # some link of the batch may touch an area (else every factor is 1)
        if not (sc.areas and k):
            return touch, inside, jam
        full = lens > 0
        rmax = np.full(nb, -np.inf)
        rmax[full] = np.maximum.reduceat(r, off[:-1][full])
        for area, (x0, y0, x1, y1), (w0, w1), mv in zip(sc.areas, self.boxes, self.windows, self.motions):
            # a moving area: the link's ends taken relative to where the area is at each
            # transmission's time (the same as moving the area there)
            shift = mv.offsets(ts).reshape(-1, 2) if mv is not None else None
            ox, oy = (xs, ys) if shift is None else (xs - shift[:, 0], ys - shift[:, 1])
            # transmissions whose longest link could reach the area's box while it is on
            near = (full & (w0 <= ts) & (ts < w1) & (x0 - rmax <= ox) & (ox <= x1 + rmax)
                    & (y0 - rmax <= oy) & (oy <= y1 + rmax))
            if not near.any():
                continue
            jam = True
            m = slice(None) if near.all() else near[tx]  # every link (as in small swarms): no masks
            tm = tx[m]
            cx, cy = xc[m], yc[m]
            if shift is not None:
                cx, cy = cx - shift[tm, 0], cy - shift[tm, 1]
            if isinstance(area, Prism):  # bounded in altitude: the link's ends' altitudes
                hit, ends_in = area.touch_and_inside(ox[tm], oy[tm], cx, cy, zs[tm], zc[m])
            else:
                hit, ends_in = area.touch_and_inside(ox[tm], oy[tm], cx, cy)
            touch[m] |= hit
            inside[m] |= ends_in
        return touch, inside, jam

    def draw(self, g: Links, l0: int, l1: int, kind: str, size_bytes: int | None = None) -> Draws:
        """Delivery, delays, log sampling and admission of links l0..l1-1, in link order
        (``size_bytes``: a protocol message's own size, instead of its kind's)."""
        md = self.md
        p = g.p[l0:l1]
        delivered = self.channel.delivered(p, self.rng_channel)
        nd = int(np.count_nonzero(delivered))
        dl = np.zeros(nd)
        if nd and self.channel.delays:
            dl = np.full(nd, self.fixed_delay[kind] if size_bytes is None else self._fixed(size_bytes))
            if md.propagation_delay:
                dl = dl + g.r[l0:l1][delivered] / SPEED_OF_LIGHT_MPS
            if self.jitter:
                dl = dl + self.rng_delay.uniform(0.0, md.jitter_max_s, nd)
        logged = None
        if self.log_mode == "sampled":
            logged = self.rng_log.random(l1 - l0) < self.fraction
        measured, prr_update = self.receiver.measure(g, l0, l1, delivered, kind)
        if self.threshold:
            admitted = delivered.copy()
            admitted[delivered] = measured >= self.p_t
        else:
            admitted = delivered
        return Draws(delivered, dl, measured, logged, admitted, prr_update)

    def streams_state(self):
        return [r.bit_generator.state for r in self._streams]

    def restore_streams(self, states) -> None:
        """Take back draws (a window cut short gives its draws past the cut back)."""
        for r, st in zip(self._streams, states):
            r.bit_generator.state = st

    def account(self, g: Links, b0: int, l0: int, l1: int, d: Draws, kind: str, seqs: np.ndarray,
                size_bytes: int | None = None):
        """Count links l0..l1-1 and write their packet log (transmissions from b0 on, with
        sequence numbers ``seqs``); commit the reception-ratio state. Returns the arrival time
        and the measured quality of each admitted link."""
        c = self.counts
        delivered, dl, admitted = d.delivered, d.delay, d.admitted
        self.receiver.commit(d.prr_update)
        nd = len(dl)
        na = int(np.count_nonzero(admitted))
        in_range = g.in_range[l0:l1]
        c["candidates"] += l1 - l0
        c["delivered"] += nd
        c["admitted"] += na
        c["candidates_in_range"] += int(np.count_nonzero(in_range))
        c["delivered_in_range"] += int(np.count_nonzero(delivered & in_range))
        full = None
        if self.log_mode != "counters" or na != nd:
            full = np.full(l1 - l0, np.nan)
            full[delivered] = dl
        if self.log_mode != "counters" and self.packets is not None:
            on_air = self.frame_bytes[kind] if size_bytes is None else size_bytes + self.md.overhead_bytes
            measured = np.full(l1 - l0, np.nan)
            measured[delivered] = d.measured
            keep = d.logged
            sl = slice(l0, l1) if keep is None else np.nonzero(keep)[0] + l0
            dk = full if keep is None else full[keep]
            t = g.t[sl]
            m = len(dk)
            if m:
                self.packets.append(
                    t_tx_s=t, t_rx_s=np.where(np.isnan(dk), np.nan, t + dk), src=g.src[sl].astype(np.int32),
                    dst=g.dst[sl].astype(np.int32), kind=[kind] * m, seq=seqs[g.tx[sl] - b0],
                    distance_m=g.r[sl], p_receive=g.p[sl], jammed=g.jammed[sl], inside=g.inside[sl],
                    delivered=delivered if keep is None else delivered[keep],
                    admitted=admitted if keep is None else admitted[keep], delay_s=dk,
                    quality_measured=measured if keep is None else measured[keep],
                    t_gen_s=t, cause=np.where(delivered if keep is None else delivered[keep], "received", "lost"),
                    sinr_db=np.full(m, np.nan), interferer_agent=np.full(m, np.nan),
                    interferer_jammer=np.full(m, np.nan), bytes_on_air=np.full(m, on_air, np.int32),
                )
        if not na:
            return np.zeros(0), np.zeros(0)
        sel = np.nonzero(admitted)[0] + l0
        return g.t[sel] + (dl if na == nd else full[admitted]), d.measured[admitted[delivered]]
