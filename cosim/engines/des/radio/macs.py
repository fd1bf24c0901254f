"""The medium access rules of the shared channel (``medium.mac``), one class each.

A MAC takes a generated packet from the radio (``enqueue``), decides when it goes on air (it
calls the radio's ``start_tx``), and hears when the radio's airtime is over (``airtime_over``):

- ``NoMac``: on air at once; a packet that finds its radio transmitting is dropped
  (``dropped_busy``);
- ``Aloha``: a bounded queue per radio, each packet on air as soon as the one before it ended;
- ``Csma``: 802.15.4's unslotted CSMA/CA: a random backoff of 0 .. 2^BE - 1 unit periods, a
  clear channel assessment over ``cca_s`` (energy below the threshold), BE raised up to
  ``max_be`` after a busy channel, the packet dropped after ``max_backoffs`` busy assessments,
  then the turnaround before the transmission.

``make_mac`` is the one place that reads the kind's name.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from cosim.engines.des.scheduling import Priority, at_heap_time

__all__ = ["Mac", "NoMac", "Aloha", "Csma", "make_mac"]


class Mac:
    """The interface, and the queue the queued MACs share. ``radio``: the radio whose packets this
    MAC sends (its ``start_tx``, ``on_air_until``, ``env`` and ``medium``)."""

    name = ""

    def __init__(self, radio, md, n: int, rng_mac: np.random.Generator):
        self.radio = radio
        self.queue_len = md.queue_packets
        self.rng = rng_mac
        self.queue: list[deque] = [deque() for _ in range(n)]
        self.busy = np.zeros(n, bool)  # contending or on air

    def enqueue(self, i: int, t: float, pkt) -> None:
        """A packet of radio i, ready at t: queued (dropped when the queue is full)."""
        md = self.radio.medium
        if len(self.queue[i]) >= self.queue_len:
            md.dropped(i, t, pkt[0], pkt[1], md.take_seq(i), "dropped_queue", pkt[2])
            return
        self.queue[i].append(pkt)
        if not self.busy[i]:
            self.access(i, t)

    def access(self, i: int, t: float) -> None:
        """Radio i contends for the channel for the packet at the head of its queue."""
        raise NotImplementedError

    def airtime_over(self, i: int, t: float) -> None:
        """Radio i's transmission ended at t: the next packet of its queue, if any."""
        if self.queue[i]:
            self.access(i, t)
        else:
            self.busy[i] = False


class NoMac(Mac):
    name = "none"

    def enqueue(self, i: int, t: float, pkt) -> None:
        radio = self.radio
        md = radio.medium
        if radio.on_air_until[i] > t:
            md.dropped(i, t, pkt[0], pkt[1], md.take_seq(i), "dropped_busy", pkt[2])
            return
        radio.start_tx(i, t, pkt)

    def airtime_over(self, i: int, t: float) -> None:
        pass


class Aloha(Mac):
    name = "aloha"

    def access(self, i: int, t: float) -> None:
        self.busy[i] = True
        self.radio.start_tx(i, t, self.queue[i].popleft())


class Csma(Mac):
    name = "csma"

    def __init__(self, radio, md, n, rng_mac):
        super().__init__(radio, md, n, rng_mac)
        self.c = md.csma
        self.cca_thr = 10.0 ** (self.c.cca_threshold_dbm / 10.0)
        # how far back before its end an assessment senses: its whole duration, or (cca_sense =
        # "end") an instant (1 ns: what is on air, or emitting, as it ends)
        self.cca_look = self.c.cca_s if self.c.cca_sense == "window" else 1e-9

    def access(self, i: int, t: float) -> None:
        self.busy[i] = True
        self._backoff(i, t, 0, self.c.min_be)

    def _backoff(self, i: int, t: float, nb: int, be: int) -> None:
        c, env = self.c, self.radio.env
        wait = int(self.rng.integers(0, 2**be)) * c.backoff_unit_s
        ev = at_heap_time(env, t + wait + c.cca_s, Priority.RADIO)
        ev.callbacks.append(lambda _e: self._cca(i, env.now, nb, be))

    def _cca(self, i: int, t: float, nb: int, be: int) -> None:
        c, radio = self.c, self.radio
        if radio.medium.channel_clear(i, t - self.cca_look, t, c.cca_mode, self.cca_thr):
            pkt = self.queue[i].popleft()
            if c.turnaround_s > 0:
                ev = at_heap_time(radio.env, t + c.turnaround_s, Priority.RADIO)
                ev.callbacks.append(lambda _e: radio.start_tx(i, radio.env.now, pkt))
            else:
                radio.start_tx(i, t, pkt)
            return
        nb, be = nb + 1, min(be + 1, c.max_be)
        if nb > c.max_backoffs:
            kind, t_gen, report = self.queue[i].popleft()
            md = radio.medium
            md.dropped(i, t, kind, t_gen, md.take_seq(i), "dropped_busy", report)
            self.airtime_over(i, t)
            return
        self._backoff(i, t, nb, be)


_KINDS = {c.name: c for c in (NoMac, Aloha, Csma)}


def make_mac(radio, md, n: int, rng_mac: np.random.Generator) -> Mac:
    """The MAC of ``medium`` (a MediumConfig) for the n radios of ``radio``."""
    return _KINDS[md.mac](radio, md, n, rng_mac)
