"""``cosim bench``: speed and memory of the des engine on two fixed workloads.

- ``comm-unit-disk``: communication only, to compare with other simulators:
  N nodes, random waypoint at 10 m/s in a 300 m x 300 m arena, a 30-byte
  broadcast every 0.1 s per node (random phase), unit-disk range 100 m, no
  loss, no delay; every delivered packet is admitted into a table.
- ``comm-sinr``: comm-unit-disk's nodes, arena and mobility on the shared
  channel (``medium.channel = "sinr"``, unslotted CSMA/CA, 250 kbit/s): every
  candidate within the interference reach (232 m) is a reception evaluated
  against the summed interference; ``us_per_reception`` is its cost.
- ``swarm``: the full co-simulation: the paper's controller on N agents on a
  jittered grid at about 20 neighbours in range (25.2 m spacing), flown by
  multirotor vehicles (``vehicle.model = "multirotor"``: 10 m/s, 2.5 m/s^2,
  a 0.2 s lag, 0.05 s physics steps), beacons and control at 10 Hz, the
  paper channel with 2 ms latency and 0-5 ms jitter, one square jamming area
  in the middle of the swarm, piggybacked jam points. ``--set
  vehicle.model=point`` runs the paper's point agents instead.

The candidate graph is rebuilt every 0.25 s (comm) and 0.1 s (swarm): its
margin is 2 x twice the fastest agent's speed x the period, and at 1 s it
made twice as many candidates as receivers in range (measured: 40 against
19 per beacon at N = 1000, 23.8 s against 18.4 s wall for 20 s simulated).
The swarm workload keeps only candidates with a(r) >= P_T
(``medium.candidate_p_min = 0.94``): farther packets can never be admitted.

Each (workload, N, repetition) runs in a fresh subprocess, so its peak RSS is
its own (it includes the interpreter, the imports and the one-time set-up of
the Parquet writer, done before the run: ``_warm_parquet``). Only the
simulation is timed (not interpreter start-up or imports: ``_warm_imports`` imports, before the
clock starts, the modules a run would import on its way).
Packets are counted, not logged; metrics are sampled once per simulated
second. ``beacon_groups`` and ``beacons_alone`` are the radio's sets of numpy
calls (a run of a window's beacons, or one beacon sent on its own: one of its
links delivers onto an arrived beacon carrying jam points new to the receiver)
and the beacons sent alone; ``beacon_reads`` the senders that read their tables before
beaconing (run.json's ``radio_counts``).
"""

from __future__ import annotations

import json
import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cosim.config import parse_config

__all__ = ["WORKLOADS", "POINT", "workload_config", "run_one", "measure", "run_bench"]

WORKLOADS = ("comm-unit-disk", "swarm", "comm-sinr")
#: the override that flies the swarm workload's agents as the paper's points (as it did before its
#: multirotors): the fixed-seed digests, the engine's equivalence tests and the floor tools use it
POINT = ('vehicle.model="point"',)
SPACING_M = math.sqrt(math.pi * 63.646**2 / 20.0)  # ~20 neighbours within the paper's range R


def workload_config(workload: str, n: int, duration_s: float, seed: int = 0, sets: tuple = ()):
    """The RunConfig of a benchmark workload with n agents (``sets``: KEY=VALUE overrides, as
    ``cosim run --set``; a bad one is a ConfigError naming it)."""
    if sets:
        from cosim.config import apply_overrides, config_to_dict
        from cosim.config.raw import given_keys

        base = config_to_dict(workload_config(workload, n, duration_s, seed))
        return parse_config(apply_overrides(base, list(sets)), f"--workload {workload}", given_keys(list(sets)))
    rng = np.random.default_rng(np.random.SeedSequence([seed, n, WORKLOADS.index(workload)]))
    common = {
        "name": f"bench-{workload}-{n}",
        "engine": "des",
        "seed": seed,
        "logging": {"packets": "counters"},
        "output": {"algebraic_connectivity": n <= 200},
    }
    if workload in ("comm-unit-disk", "comm-sinr"):
        return parse_config(_comm_workload(workload, n, duration_s, rng, common))
    if workload == "swarm":
        return parse_config(_swarm_workload(n, duration_s, rng, common))
    raise ValueError(f"unknown workload {workload!r}; choose from {', '.join(WORKLOADS)}")


def _comm_workload(workload: str, n: int, duration_s: float, rng, common: dict) -> dict:
    """comm-unit-disk, or comm-sinr: comm-unit-disk's nodes and mobility on the shared channel
    (30-byte beacons at 10 Hz and 250 kbit/s through unslotted CSMA/CA, log-distance path loss,
    O-QPSK error rate)."""
    medium = ({"channel": "unit_disk", "unit_disk_range_m": 100.0, "latency_s": 0.0, "airtime": False,
               "propagation_delay": False, "topology_period_s": 0.25} if workload == "comm-unit-disk" else
              {"channel": "sinr", "mac": "csma", "bit_rate_bps": 250e3, "latency_s": 0.0,
               "propagation_delay": True, "topology_period_s": 0.25})
    pos = rng.uniform(0, 300, (n, 2))
    return {
        **common,
        "time": {"duration_s": duration_s, "control_period_s": 1.0},
        "swarm": {"positions_m": pos.tolist()},
        "destination": {"position_m": [150.0, 150.0]},
        "mobility": {"model": "random_waypoint", "speed_mps": 10.0, "arena_m": [300.0, 300.0]},
        "medium": medium,
        "beacon": {"period_s": 0.1, "phase": "random", "size_bytes": 30},
        "receiver": {"admission": "all", "entry_timeout_s": 0.35, "quality": "exact"},  # nothing to measure
        "detection": {"enabled": False},
        "sharing": {"mode": "oracle"},  # no jam payload on beacons: communication only
        "output": {**common["output"], "sample_every_steps": 1},
    }


def _swarm_workload(n: int, duration_s: float, rng, common: dict) -> dict:
    """The full co-simulation: a grid swarm on the paper channel flying past a jamming square."""
    side = math.ceil(math.sqrt(n))
    extent = (side - 1) * SPACING_M
    c = extent / 2
    half = max(extent / 8, 10.0)
    # grid cells row by row, none within 2 m of the jamming square: an agent that starts inside
    # it has no link and is isolated at every tick (as in lockstep), a detection storm that
    # would measure the learning loop, not the engine
    cells, k = [], 0
    while len(cells) < n:
        x, y = (k % side) * SPACING_M, (k // side) * SPACING_M
        if not (c - half - 2.0 <= x <= c + half + 2.0 and c - half - 2.0 <= y <= c + half + 2.0):
            cells.append((x, y))
        k += 1
    pos = np.array(cells, dtype=float) + rng.uniform(-2.0, 2.0, (n, 2))
    return {
        **common,
        "time": {"duration_s": duration_s, "control_period_s": 0.1},
        "swarm": {"positions_m": pos.tolist()},
        "destination": {"position_m": [extent * 3, extent * 3]},
        "vehicle": {"model": "multirotor"},
        "controller": {"gradient": {"gain": 0.5}, "movement": {
            "destination_speed_mps": 2.0, "avoid_speed_mps": 3.0, "avoid_outer_m": 20.0,
            "edge_speed_mps": 1.0, "edge_radius_m": 5.0, "repeat": "once"}},
        "jamming": {"areas": [{"kind": "rect", "min_m": [c - half, c - half], "max_m": [c + half, c + half]}]},
        "medium": {"channel": "paper", "latency_s": 0.002, "bit_rate_bps": 250000.0, "jitter": "uniform",
                   "jitter_max_s": 0.005, "candidate_p_min": 0.94, "topology_period_s": 0.1},
        "beacon": {"period_s": 0.1, "phase": "random", "size_bytes": 30},
        "receiver": {"entry_timeout_s": 0.35},
        "sharing": {"mode": "piggyback"},
        "output": {**common["output"], "sample_every_steps": 10},
    }


def _warm_parquet(path: Path) -> None:
    """Write one row with the run folders' writer settings before the run.

    The first Parquet write of a process costs about 43 MB of resident memory once
    (pyarrow's compression and memory pool set themselves up; measured), whatever the
    run's length. A short run may not write a row group before its end while a long one
    does, so without this the peak RSS of a short and a long run would differ by that
    one-time cost, not by anything that grows with run length.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"x": [0.0]}), path, compression="zstd")


def _warm_imports() -> None:
    """Import what a run imports on its way (the engines, the channel models and scipy's parts
    they use), so the timed part is the simulation only."""
    import importlib

    for name in (
        "cosim.engines.des",
        "cosim.engines.lockstep",
        "cosim.runs.capacity",
        "cosim.recording.folders",
        "cosim.api",
        "cosim.models.radio",
        "cosim.models.metrics",
        "scipy.sparse.csgraph",
        "scipy.special",
    ):
        importlib.import_module(name)


def _probe_samples(marks: list):
    """Record (simulated t, wall clock, deliveries and transmissions so far, known (agent, jam point) pairs) after
    each of the engine's samples (every workload samples once per simulated second); returns the
    function that takes the probe away. It reads counters only: the run is the same."""
    from cosim.engines.des.engine import DesEngine

    plain = DesEngine.sample

    def sample(self, t):
        plain(self, t)
        c = self.medium.counts
        marks.append(
            (t, time.perf_counter(), c["delivered"], int(self.knowledge.known_counts().sum()), c["transmissions"])
        )

    DesEngine.sample = sample
    return lambda: setattr(DesEngine, "sample", plain)


def segments(t_start: float, marks: list, every_s: float) -> list[dict]:
    """The run cut every ``every_s`` simulated seconds (and at its end): wall time, transmissions,
    deliveries, us per delivery and real-time factor of each piece, and the known pairs at its end.
    The first piece, from t = 0 to the first sample at 0 s, is the set-up (the candidates, the
    processes)."""
    out, prev = [], (0.0, t_start, 0, 0, 0)
    for k, m in enumerate(marks):
        t = m[0]
        if not (k == 0 or k == len(marks) - 1 or abs(t / every_s - round(t / every_s)) < 1e-9):
            continue
        wall, dlv = m[1] - prev[1], m[2] - prev[2]
        out.append(
            {
                "t0_s": prev[0],
                "t1_s": t,
                "wall_s": round(wall, 4),
                "transmissions": m[4] - prev[4],
                "deliveries": dlv,
                "us_per_delivery": round(wall / dlv * 1e6, 4) if dlv else None,
                "realtime_factor": round((t - prev[0]) / wall, 3) if t > prev[0] and wall > 0 else None,
                "known_jam_pairs": m[3],
            }
        )
        prev = m
    return out


def run_one(
    workload: str, n: int, duration_s: float, seed: int = 0, sets: tuple = (), segment_s: float | None = None
) -> dict:
    """Run one workload in this process (with ``sets``, KEY=VALUE overrides) and return its
    measurements (with ``segment_s``, also ``segments``: the run cut every that many simulated
    seconds)."""
    cfg = workload_config(workload, n, duration_s, seed, sets)
    return {"workload": workload, **({"sets": list(sets)} if sets else {}), **measure(cfg, n, segment_s)}


def measure(cfg, n: int, segment_s: float | None = None) -> dict:
    """Run ``cfg`` (n agents) in this process and return what ``run_one`` reports of it (but the
    workload's name)."""
    from cosim.runs.runner import run_experiment

    marks: list = []
    with tempfile.TemporaryDirectory(prefix="cosim-bench-") as tmp:
        _warm_parquet(Path(tmp) / "warm.parquet")
        _warm_imports()
        unprobe = _probe_samples(marks) if segment_s else None
        try:
            t0 = time.perf_counter()
            info = run_experiment(cfg, Path(tmp))
            wall = time.perf_counter() - t0
        finally:
            if unprobe is not None:
                unprobe()
    pc = info["packet_counts"]
    ticks = cfg.time.steps * n if cfg.mobility.model == "controller" else 0
    return {
        "agents": n,
        "wall_s": round(wall, 6),  # to the microsecond: the per-delivery figures are derived from it
        "sim_s": info["sim_time_s"],
        "transmissions": pc["transmissions"],
        "deliveries": pc["delivered"],
        "receptions": pc["candidates"],
        "us_per_reception": round(wall / pc["candidates"] * 1e6, 4) if pc["candidates"] else None,
        "admitted": pc["admitted"],
        "us_per_delivery": round(wall / pc["delivered"] * 1e6, 4) if pc["delivered"] else None,
        "beacon_groups": (info.get("radio_counts") or {}).get("groups"),
        "beacons_alone": (info.get("radio_counts") or {}).get("alone"),
        "beacon_reads": (info.get("radio_counts") or {}).get("reads"),
        "control_ticks": ticks,
        "realtime_factor": round(info["sim_time_s"] / wall, 3),
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1),
        **({"segments": segments(t0, marks, segment_s)} if segment_s else {}),
    }


def run_bench(
    workloads,
    agents,
    duration_s: float,
    repeat: int = 1,
    seed: int = 0,
    echo=print,
    sets: tuple = (),
    segment_s: float | None = None,
):
    """Every (workload, N, repetition) in its own subprocess; yields result dicts as they come."""
    for w in workloads:
        for n in agents:
            for rep in range(repeat):
                opts = json.dumps({"sets": list(sets), "segment_s": segment_s})
                cmd = [sys.executable, "-m", "cosim.runs.bench", w, str(n), repr(float(duration_s)), str(seed), opts]
                r = subprocess.run(cmd, capture_output=True, text=True)
                if r.returncode != 0:
                    raise RuntimeError(
                        f"bench {w} N={n}: {r.stderr.strip().splitlines()[-1] if r.stderr else r.returncode}"
                    )
                row = json.loads(r.stdout.strip().splitlines()[-1])
                row["repeat"] = rep
                yield row


if __name__ == "__main__":  # one measurement, as a JSON line (used by run_bench)
    w, n, d, s = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
    opts = json.loads(sys.argv[5]) if len(sys.argv) > 5 else {}
    print(json.dumps(run_one(w, n, d, s, tuple(opts.get("sets", ())), opts.get("segment_s"))))
