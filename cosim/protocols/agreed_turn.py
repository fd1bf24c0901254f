"""A turn sense the swarm agrees on (``protocols = ["cosim.protocols.agreed_turn:AgreedTurn"]``,
with ``controller.movement.turn = "adaptive"``).

The per-agent adaptive turn lets each agent choose the way round a jam point that points it
towards the destination; agents on either side of an area choose opposite ways and the formation
tears. With this protocol:

- an agent whose nearest known jam point comes within the controller's reach (``jam_reach_m``:
  an encounter starts) and that holds no proposal for that encounter **proposes** a sense,
  stamped with the time and its id: the one it is turning with if it is still in an encounter
  (its nearest point moved on along the same area), else the adaptive turn's (clockwise when the
  clockwise turn vector points towards its destination, as
  ``cosim.models.controllers.adaptive_turn``);
- every beacon carries the proposals its sender holds, one per encounter, the newest three
  (``beacon_bytes = 36``: 12 each for the sense, the proposer, the time, the hops, the point);
- an agent **adopts** a heard proposal when it holds none for that encounter (no proposal whose
  point lies within ``same_encounter_m`` of the heard one's), or when the heard one is earlier
  (then the lower proposer id on a tie). The earliest proposal for an encounter wins: every
  agent that hears it, directly or through others' beacons, ends up with it. Proposals older
  than ``ttl_s`` are forgotten;
- at each check (``check_period_s``), an agent in an encounter hands its controller the sense it
  holds (``set_turn``), and gives the choice back when the encounter ends.

Options (``[protocol_options.AgreedTurn]``): ``check_period_s`` (0.2 s, a control period),
``same_encounter_m`` (2 x jam_reach_m), ``ttl_s`` (120 s). protocol.parquet rows: ``event`` =
proposed | adopted | turned, with the sense, the proposer, the proposal's time and its hops.
"""

from __future__ import annotations

import math

from cosim.protocol import Protocol

__all__ = ["AgreedTurn", "preferred_sense"]


def preferred_sense(q, jam, dest) -> int:
    """The adaptive turn's sense at q round jam towards dest: +1 (clockwise) when the clockwise
    turn vector points towards the destination (or on a tie), else -1."""
    wx, wy = jam[0] - q[0], jam[1] - q[1]
    cw = (wy, -wx)  # eq. (16), clockwise
    dx, dy = dest[0] - q[0], dest[1] - q[1]
    return 1 if cw[0] * dx + cw[1] * dy >= 0 else -1


class AgreedTurn(Protocol):
    """See the module docstring."""

    columns = {"event": "string", "sense": "int64", "proposer": "int64", "t_proposed": "float64",
               "hops": "int64", "jam_x_m": "float64", "jam_y_m": "float64"}
    #: proposals a beacon carries at most (the newest encounters), 12 bytes each
    MAX_HELD = 3
    beacon_bytes = 12 * MAX_HELD

    def start(self):
        o = self.options
        self.period = float(o.get("check_period_s", 0.2))
        self.same_m = float(o.get("same_encounter_m", 2.0 * self.provider.jam_reach_m))
        self.ttl = float(o.get("ttl_s", 120.0))
        #: the proposals held, one per encounter: (t_proposed, proposer, sense, hops, jam_x, jam_y)
        self.held = []
        self.turning = 0
        self.provider.schedule(self.period, "check")

    # ------------------------------------------------------------ what the beacons carry
    def beacon_fields(self):
        self._forget_expired()
        return {"proposals": tuple(self.held)} if self.held else {}

    def on_beacon(self, beacon):
        for heard in beacon.fields.get("proposals", ()):
            if self.provider.now - heard[0] > self.ttl:
                continue
            t0, who, sense, hops, jx, jy = heard
            k = self._for(jx, jy)
            if k is not None and (t0, who) >= (self.held[k][0], self.held[k][1]):
                continue  # it holds this encounter's proposal already, or an earlier one
            mine = (t0, who, sense, hops + 1, jx, jy)
            if k is None:
                self.held.append(mine)
                self.held = sorted(self.held)[-self.MAX_HELD:]  # (the newest encounters)
            else:
                self.held[k] = mine
            self.provider.log(event="adopted", sense=sense, proposer=who, t_proposed=t0, hops=hops + 1,
                              jam_x_m=jx, jam_y_m=jy)

    def _for(self, x: float, y: float) -> int | None:
        """The held proposal of the encounter at (x, y) (its point within same_encounter_m), or None."""
        best, at = None, self.same_m
        for k, p in enumerate(self.held):
            d = math.hypot(p[4] - x, p[5] - y)
            if d <= at:
                best, at = k, d
        return best

    def _forget_expired(self) -> None:
        now = self.provider.now
        self.held = [p for p in self.held if now - p[0] <= self.ttl]

    # ------------------------------------------------------------ the encounter
    def on_timer(self, name):
        pv = self.provider
        near = pv.nearest_jam_point()
        sense = 0
        if near is not None and near[2] <= pv.jam_reach_m:  # in an encounter
            jx, jy, _ = near
            self._forget_expired()
            k = self._for(jx, jy)
            if k is None:  # nobody it heard proposed for this encounter: it does
                # still turning round an area (its nearest point moved on to another one, as along
                # a long or U-shaped area): it keeps its sense; else the adaptive turn's choice
                sense = self.turning or preferred_sense(pv.position(), (jx, jy), pv.destination())
                self.held.append((pv.now, self.agent, sense, 0, jx, jy))
                self.held = sorted(self.held)[-self.MAX_HELD:]
                k = self._for(jx, jy)
                pv.log(event="proposed", sense=sense, proposer=self.agent, t_proposed=pv.now, hops=0,
                       jam_x_m=jx, jam_y_m=jy)
            sense = self.held[k][2]
        if sense != self.turning:
            self.turning = sense
            pv.set_turn(sense)
            if sense:
                p = self.held[k]
                pv.log(event="turned", sense=sense, proposer=p[1], t_proposed=p[0], hops=p[3],
                       jam_x_m=p[4], jam_y_m=p[5])
        pv.schedule(self.period, "check")
