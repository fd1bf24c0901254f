"""The reference the beacon windows are checked against: one SimPy event per beacon.

``PerBeaconEngine`` is the co-simulation engine with the radio process
replaced by one process per agent that sends each of its beacons as its own
SimPy event (``Radio.send_one``, a window of one) at ``Priority.RADIO``, in
the order SimPy's heap gives. This is what the windows must reproduce bit for
bit (tests/equivalence/test_beacon_batching.py), passed to ``run_experiment(cfg, out, engine=PerBeaconEngine)``.
"""

from __future__ import annotations

from cosim.engines.des.engine import DesEngine
from cosim.engines.des.scheduling import Priority, at_heap_time


class PerBeaconEngine(DesEngine):
    def radio_processes(self) -> list:
        return [self._beacons(i) for i in range(self.n)]

    def _beacons(self, i: int):
        period = self.cfg.beacon.period_s
        phase = float(self.radio.phases[i])
        m = 0
        t = phase
        while t <= self.end:  # a beacon at the end instant still reaches the final sample
            yield at_heap_time(self.env, t, Priority.RADIO)
            self.radio.send_one(i, t)
            m += 1
            t = phase + m * period

