"""comm-unit-disk side by side with GrADyS-SIM NextGen, the peer simulator written in Python.

    python tools/peer_gradys.py [--agents 200] [--duration 60] [--repeat 3] [--gradys-update-s 0.01]
                                [--spectrum] [--venv DIR]

The same workload on both: N nodes placed uniformly in a 300 m x 300 m arena, random waypoint
at 10 m/s inside it, a 30-byte broadcast from every node every 0.1 s (first at a uniform random
phase), unit-disk range 100 m, no loss, no delay; every delivered packet is written into the
receiver's neighbour table (sender -> arrival time, message). cosim runs ``cosim bench
--workload comm-unit-disk`` (each repetition in its own process), by default without the
algebraic connectivity in its metrics samples (an eigen-decomposition per simulated second that
GrADyS has nothing like; ``--spectrum`` keeps it, as ``cosim bench`` runs it). cosim still logs
its samples (positions, components) to Parquet; GrADyS logs nothing. GrADyS runs a protocol
written here (``_GRADYS_SCRIPT``) through its ``SimulationBuilder``, ``CommunicationHandler``
(``CommunicationMedium(transmission_range=100)``), ``TimerHandler`` and
``MasslessMobilityHandler`` (``RandomMobilityPlugin``, z fixed at 0), with its execution logging
off and its mobility updated every ``--gradys-update-s`` (its default 0.01 s; 0.1 s has ten times
fewer mobility events and moves nodes in 1 m jumps, cosim's positions are exact at every
instant). Only the simulation is timed on either side (not interpreter start-up, imports or
building the scenario); repetitions alternate between the two, so a busy spell hits both.

GrADyS is not a dependency of cosim: the first run makes a virtual environment (default
``~/.cache/cosim-peer/gradysim-<version>``) and installs the pinned release into it from the
package index, its dependencies at the versions of ``tools/peer_gradys_constraints.txt`` (those
it had when docs/performance.md's numbers were measured); later runs reuse it. Prints one line
per run and the medians, and the ratio of the medians of wall time and of microseconds per
delivery.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import venv
from pathlib import Path

GRADYS_VERSION = "0.8.2"
#: GrADyS's dependencies at the versions they had when it was measured (pip constraints)
CONSTRAINTS = Path(__file__).with_name("peer_gradys_constraints.txt")

_GRADYS_SCRIPT = r'''
import json, random, sys, time
from gradysim.protocol.interface import IProtocol
from gradysim.protocol.messages.communication import BroadcastMessageCommand
from gradysim.protocol.plugin.random_mobility import RandomMobilityConfig, RandomMobilityPlugin
from gradysim.simulator.handler.communication import CommunicationHandler, CommunicationMedium
from gradysim.simulator.handler.mobility import MobilityHandler, MobilityConfiguration
from gradysim.simulator.handler.timer import TimerHandler
from gradysim.simulator.simulation import SimulationBuilder, SimulationConfiguration

n, duration, seed, update_s = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
random.seed(seed)
PERIOD = 0.1
delivered = [0]

class Beacon(IProtocol):
    def initialize(self):
        self.table = {}
        self.me = self.provider.get_id()
        self.seq = 0
        self.walk = RandomMobilityPlugin(self, RandomMobilityConfig(x_range=(0, 300), y_range=(0, 300),
                                                                    z_range=(0, 0)))
        self.walk.initiate_random_trip()
        self.provider.schedule_timer("beacon", self.provider.current_time() + random.uniform(0, PERIOD))

    def handle_timer(self, timer):
        self.seq += 1
        msg = f"{self.me:08d}:{self.seq:010d}".ljust(30, ".")  # 30 bytes
        self.provider.send_communication_command(BroadcastMessageCommand(msg))
        self.provider.schedule_timer("beacon", self.provider.current_time() + PERIOD)

    def handle_packet(self, message):
        self.table[int(message[:8])] = (self.provider.current_time(), message)
        delivered[0] += 1

    def handle_telemetry(self, telemetry):
        pass  # the plugin wraps this: a new waypoint when the current one is reached

    def finish(self):
        pass

builder = SimulationBuilder(SimulationConfiguration(duration=duration, execution_logging=False))
builder.add_handler(TimerHandler())
builder.add_handler(CommunicationHandler(CommunicationMedium(transmission_range=100.0)))
builder.add_handler(MobilityHandler(MobilityConfiguration(update_rate=update_s, default_speed=10.0)))
for _ in range(n):
    builder.add_node(Beacon, (random.uniform(0, 300), random.uniform(0, 300), 0.0))
sim = builder.build()
t0 = time.perf_counter()
sim.start_simulation()
wall = time.perf_counter() - t0
print(json.dumps({"wall_s": wall, "deliveries": delivered[0]}))
'''


def gradys_python(root: Path) -> Path:
    """The interpreter of a virtual environment with GrADyS installed (made on first use)."""
    py = root / "bin" / "python"
    if not py.exists():
        print(f"installing gradysim=={GRADYS_VERSION} into {root} (once)", file=sys.stderr)
        venv.create(root, with_pip=True)
        subprocess.run([str(py), "-m", "pip", "install", "-q", "-c", str(CONSTRAINTS), f"gradysim=={GRADYS_VERSION}"],
                       check=True)
    return py


def run_gradys(py: Path, n: int, duration: float, seed: int, update_s: float) -> dict:
    out = subprocess.run([str(py), "-c", _GRADYS_SCRIPT, str(n), str(duration), str(seed), repr(update_s)],
                         check=True, capture_output=True, text=True).stdout
    r = json.loads(out.strip().splitlines()[-1])
    r["us_per_delivery"] = r["wall_s"] / r["deliveries"] * 1e6 if r["deliveries"] else float("nan")
    return r


def run_cosim(n: int, duration: float, seed: int, spectrum: bool) -> dict:
    from cosim.runs.bench import run_bench

    sets = () if spectrum else ("output.algebraic_connectivity=false",)
    (r,) = list(run_bench(["comm-unit-disk"], [n], duration, repeat=1, seed=seed, echo=lambda *_: None, sets=sets))
    return {"wall_s": r["wall_s"], "deliveries": r["deliveries"], "us_per_delivery": r["us_per_delivery"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, default=200)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--gradys-update-s", type=float, default=0.01,
                    help="GrADyS's mobility update interval (its default 0.01 s; 0.1 s: ten times fewer events)")
    ap.add_argument("--spectrum", action="store_true",
                    help="cosim as `cosim bench` runs it, with the algebraic connectivity (an eigen-decomposition) "
                    "in every metrics sample; without it (the default) each side only moves nodes and fills tables")
    ap.add_argument("--venv", type=Path, default=Path.home() / ".cache" / "cosim-peer" / f"gradysim-{GRADYS_VERSION}")
    a = ap.parse_args(argv)
    if a.agents < 2 or a.duration <= 0 or a.repeat < 1 or a.gradys_update_s <= 0:
        print("peer_gradys: --agents >= 2, --duration > 0, --repeat >= 1 and --gradys-update-s > 0", file=sys.stderr)
        return 2
    py = gradys_python(a.venv)
    rows = {"cosim": [], "gradys": []}
    for k in range(a.repeat):  # interleaved, so a busy spell of the machine hits both
        for name in ("cosim", "gradys"):
            r = (run_cosim(a.agents, a.duration, k, a.spectrum) if name == "cosim"
                 else run_gradys(py, a.agents, a.duration, k, a.gradys_update_s))
            rows[name].append(r)
            print(f"{name:7s} N={a.agents} {a.duration:g} s  wall {r['wall_s']:8.2f} s  deliveries "
                  f"{r['deliveries']:>10d}  {r['us_per_delivery']:7.3f} us/delivery", flush=True)
    med = {name: {key: statistics.median(r[key] for r in rs) for key in ("wall_s", "us_per_delivery")}
           for name, rs in rows.items()}
    for name in rows:
        print(f"median {name:7s} wall {med[name]['wall_s']:8.2f} s  {med[name]['us_per_delivery']:7.3f} us/delivery")
    print(f"GrADyS / cosim: wall {med['gradys']['wall_s'] / med['cosim']['wall_s']:.1f}x, per delivery "
          f"{med['gradys']['us_per_delivery'] / med['cosim']['us_per_delivery']:.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
