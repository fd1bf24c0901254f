"""What a receiver measures of a delivered packet (``receiver.quality``), one class each.

The measured quality is what the agent's controller uses as the link's a_ij (and what the
threshold admission compares with P_T); it is never the truth unless the receiver is the labelled
oracle ``exact``:

- ``ExactReceiver`` (oracle): the link's true quality, a x jamming factor;
- ``RssiReceiver``: the quality of an SNR (an RSSI/LQI report) measured with a log-normal error
  of ``receiver.rssi_error_db``: q^(10^(-X/10)), X ~ N(0, sigma); on the shared channel the SNR is
  the packet's lowest SINR, q = exp(-c / SINR);
- ``PrrReceiver``: the reception ratio of the sender's last ``receiver.prr_window`` beacon numbers
  (per link, in a ``LinkStore``: first and last number heard, a bit per number), with the Beta
  prior ``receiver.prr_prior`` = (a, b): (k + a) / (n + a + b), k heard of the n numbers of the
  window since the first heard (a first packet measures (1 + a) / (1 + a + b), 2/3 with the
  default, so one packet does not admit a link).

``make_receiver`` is the one place that reads the kind's name.
"""

from __future__ import annotations

import numpy as np

from cosim.engines.des.linkstore import LinkStore

__all__ = ["Receiver", "ExactReceiver", "RssiReceiver", "PrrReceiver", "make_receiver", "receiver_class"]


class Receiver:
    """The interface: ``measure`` a batch's delivered links, ``commit`` what it leaves behind."""

    name = ""

    def __init__(self, rx, n: int, rng_measure: np.random.Generator):
        self.rng = rng_measure

    def measure(self, g, l0: int, l1: int, delivered: np.ndarray, kind: str):
        """(the measured quality of each delivered link of links l0..l1-1 of ``g``, the state it
        leaves, to ``commit`` once the links are accounted)."""
        raise NotImplementedError

    def measure_sinr(self, g, delivered: np.ndarray, sinr_min: np.ndarray, kind: str, c_quality: float):
        """The same for one transmission of the shared channel, whose links' lowest SINR over the
        airtime is ``sinr_min`` (c_quality: the c of q = exp(-c / SINR)); committed here."""
        measured, update = self.measure(g, 0, len(g.dst), delivered, kind)
        self.commit(update)
        return measured

    def commit(self, update) -> None:
        """Keep the state measured links leave behind (nothing for a memoryless receiver)."""

    def as_read(self, rows: np.ndarray, cols: np.ndarray, quality: np.ndarray, age_s: np.ndarray) -> np.ndarray:
        """The quality table entries (receiver ``rows``, sender ``cols``) stand for when read
        ``age_s`` after they arrived: what was measured (a packet's measurement does not age)."""
        return quality


class ExactReceiver(Receiver):
    name = "exact"

    def measure(self, g, l0, l1, delivered, kind):
        return g.quality[l0:l1][delivered], None


class RssiReceiver(Receiver):
    name = "rssi"

    def __init__(self, rx, n, rng_measure):
        super().__init__(rx, n, rng_measure)
        self.sigma_db = rx.rssi_error_db

    def _noisy(self, true_q: np.ndarray) -> np.ndarray:
        # q = exp(-c / SNR): an SNR measured with a log-normal error of sigma dB gives q^(10^(-X/10))
        noise = self.rng.standard_normal(len(true_q))
        return true_q ** (10.0 ** (-self.sigma_db * noise / 10.0))

    def measure(self, g, l0, l1, delivered, kind):
        return self._noisy(g.quality[l0:l1][delivered]), None

    def measure_sinr(self, g, delivered, sinr_min, kind, c_quality):
        return self._noisy(np.exp(-c_quality / sinr_min[delivered]))


class PrrReceiver(Receiver):
    name = "prr"
    #: bytes per link heard of its state (first, last, bits and their own hash table)
    BYTES_PER_LINK = 120

    def __init__(self, rx, n, rng_measure):
        super().__init__(rx, n, rng_measure)
        self.window = rx.prr_window
        self.a, self.b = map(float, rx.prr_prior)
        self.period = None  # the beacon period (set by the medium): how many numbers a silence skips
        # kept per link heard (cosim.engines.des.linkstore), read like (n, n) arrays
        self.store = LinkStore(n)
        self.first = self.store.field("first", (), np.int64, 0)
        self.last = self.store.field("last", (), np.int64, -1)
        self.bits = self.store.field("bits", (), np.uint64, 0)

    def measure(self, g, l0, l1, delivered, kind):
        d_, s_ = g.dst[l0:l1][delivered], g.src[l0:l1][delivered]
        last = self.last[d_, s_]
        first = self.first[d_, s_]
        bits = self.bits[d_, s_]
        w = self.window
        keep = np.uint64((1 << w) - 1)
        if kind != "beacon":  # a report is not numbered: the estimate as it stands
            heard = np.minimum(w, last - first + 1)
            est = self._ratio(np.bitwise_count(bits & keep), np.maximum(heard, 1))
            return np.where(last >= 0, est, 0.0), None
        b = g.beacon_no[g.tx[l0:l1][delivered]]
        gap = b - last
        fresh = (last < 0) | (gap >= w)
        shifted = np.left_shift(bits, np.minimum(gap, 63).astype(np.uint64)) | np.uint64(1)
        bits = np.where(fresh, np.uint64(1), shifted) & keep
        first = np.where(last < 0, b, first)
        heard = np.minimum(w, b - first + 1)
        return self._ratio(np.bitwise_count(bits), heard), (d_, s_, b, first, bits)

    def as_read(self, rows, cols, quality, age_s):
        """The reception ratio decays while nothing arrives: an entry read age_s after its beacon
        arrived counts the floor(age_s / beacon period) beacon numbers since as missed (shifted
        out of the window like lost ones)."""
        if self.period is None or not len(rows):
            return quality
        missed = np.floor(np.asarray(age_s, float) / self.period + 1e-9).astype(np.int64)
        if not missed.any():
            return quality
        last, first, bits = self.last[rows, cols], self.first[rows, cols], self.bits[rows, cols]
        w = self.window
        keep = np.uint64((1 << w) - 1)
        bits = np.where(missed >= w, np.uint64(0), np.left_shift(bits, np.minimum(missed, 63).astype(np.uint64))) & keep
        heard = np.minimum(w, last + missed - first + 1)
        est = self._ratio(np.bitwise_count(bits), np.maximum(heard, 1))
        return np.where((missed > 0) & (last >= 0), est, quality)

    def _ratio(self, k, n):
        if self.a == 0 and self.b == 0:
            return k / n
        return (k + self.a) / (n + self.a + self.b)

    def commit(self, update) -> None:
        if update is not None:
            d_, s_, b, first, bits = update
            self.last[d_, s_] = b
            self.first[d_, s_] = first
            self.bits[d_, s_] = bits


_KINDS = {c.name: c for c in (ExactReceiver, RssiReceiver, PrrReceiver)}


def receiver_class(rx) -> type[Receiver]:
    """The class of ``receiver`` (a ReceiverConfig): what it measures, and its memory per link."""
    return _KINDS[rx.quality]


def make_receiver(rx, n: int, rng_measure: np.random.Generator) -> Receiver:
    """The receiver of ``receiver`` (a ReceiverConfig) for n agents, drawing on ``rng_measure``."""
    return receiver_class(rx)(rx, n, rng_measure)
