"""What the swarm workload's channel alone costs: a bound under the whole co-simulation, measured.

    python tools/channel_floor.py [--agents 1000,10000] [--duration 60] [--still-duration 10]
                                  [--shrink 1.0,1.25,1.5,1.8] [--json]

The swarm workload of ``cosim bench`` does, for each of its deliveries, the channel's work (each
candidate link's geometry and a(r), the Bernoulli draw, the delay, the receiver's measured quality,
the table writes) and, besides, everything else: control ticks, jamming, jam points carried and
learned, the windows those cut short. This tool measures the first part alone and what it adds up
to over the swarm's own deliveries:

1. **The channel with nothing else.** The swarm workload's agents, channel, beacons, receiver and
   tables, with the agents held still (random waypoint at 1 um/s in an arena of 10^6 m), no control
   tick (a period of 1 s, with nothing to control), no jamming area, no detection and no jam points
   on the beacons (oracle sharing, with nothing to share). It is run at the workload's spacing and
   at spacings shrunk by each ``--shrink`` factor, because the swarm contracts as it flies (more
   deliveries per transmission, and a delivery costs less when a window carries more of them).
   Each run in a fresh process, ``--still-duration`` simulated seconds.
2. **The swarm workload itself**, cut into 5 s pieces (as ``cosim bench --segments 5`` cuts it),
   each with its deliveries per transmission, and with a timer around each of the engine's parts
   (``PARTS``: the beacon windows and what they do, the control ticks, the candidate rebuilds, the
   samples), so that the rest of the run is accounted for by part.
3. **The bound.** Each piece's deliveries times the still channel's cost per delivery at that many
   deliveries per transmission (linear between the two measured densities around it): the time
   the channel alone takes for the swarm's deliveries. Printed beside the swarm's own wall time and
   what 1x and 4x real time allow. A piece outside the measured densities is flagged (its cost is
   taken at the nearest one, which is no bound for a denser piece: widen ``--shrink``).

This is a measurement of today's engine, not of a limit of every engine: it says how much faster
the channel's code itself would have to become before a target could be met, whatever the rest
of the co-simulation cost.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import numpy as np

PIECE_S = 5
STILL = ("mobility.model=random_waypoint", "mobility.speed_mps=1e-6", "mobility.arena_m=[1e6,1e6]",
         "time.control_period_s=1.0", "detection.enabled=false", "sharing.mode=oracle", "jamming.areas=[]")


def still_config(n: int, duration: float, shrink: float, seed: int = 0):
    """The swarm workload's config with its agents held still and nothing but the channel at work,
    its grid shrunk by ``shrink`` about the origin."""
    from cosim.config import apply_overrides, config_to_dict, parse_config
    from cosim.runs.bench import POINT, workload_config

    data = config_to_dict(workload_config("swarm", n, duration, seed, POINT))
    data["swarm"]["positions_m"] = [[x / shrink, y / shrink] for x, y in data["swarm"]["positions_m"]]
    return parse_config(apply_overrides(data, list(STILL)))


def one_still(n: int, duration: float, shrink: float) -> dict:
    """One still-channel run in a fresh process (its peak memory its own)."""
    cmd = [sys.executable, __file__, "--one", str(n), repr(duration), repr(shrink)]
    r = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


#: the engine's parts timed in the swarm run: (module, class, method, label); a label starting
#: with two spaces is a part of the one above it
PARTS = (
    ("cosim.engines.des.radio.beacons", "Radio", "send_window", "beacon windows"),
    ("cosim.engines.des.radio.medium", "Medium", "links", "  links: geometry, a(r), jamming"),
    ("cosim.engines.des.radio.medium", "Medium", "draw", "  draws and the receiver's measurement"),
    ("cosim.engines.des.radio.beacons", "Radio", "_deliver", "  delivery: accounting, table writes, jam_sent"),
    ("cosim.engines.des.sharing", "Piggyback", "prepare_senders", "  senders reading their tables before they beacon"),
    ("cosim.engines.des.radio.beacons", "Radio", "_readers", "  finding the senders that may read early"),
    ("cosim.engines.des.control", "Control", "tick", "control ticks"),
    ("cosim.engines.des.control", "Control", "views", "  reading the tables: what each agent knows"),
    ("cosim.engines.des.radio.medium", "Medium", "rebuild", "candidate rebuilds"),
    ("cosim.engines.des.engine", "DesEngine", "sample", "samples (1 Hz)"),
)


def timed_parts():
    """Put a timer around each of ``PARTS`` (no other change); returns (totals by label, the
    function that takes the timers away)."""
    import importlib
    import time

    totals, undo = {}, []
    for mod, cls, name, label in PARTS:
        owner = getattr(importlib.import_module(mod), cls)
        plain = owner.__dict__[name]

        def timed(*a, _plain=plain, _label=label, **k):
            t0 = time.perf_counter()
            try:
                return _plain(*a, **k)
            finally:
                totals[_label] = totals.get(_label, 0.0) + time.perf_counter() - t0

        setattr(owner, name, timed)
        undo.append((owner, name, plain))
    return totals, lambda: [setattr(o, m, f) for o, m, f in reversed(undo)]


def one_swarm(n: int, duration: float) -> dict:
    """The swarm workload in a fresh process, cut into pieces, with its parts timed."""
    cmd = [sys.executable, __file__, "--one-swarm", str(n), repr(duration)]
    r = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def bound(pieces: list[dict], still: list[dict]) -> dict:
    """The still channel's time for the pieces' deliveries (see the module docstring, step 3)."""
    dens = np.array([s["deliveries"] / s["transmissions"] for s in still])
    cost = np.array([s["us_per_delivery"] for s in still])
    order = np.argsort(dens)
    dens, cost = dens[order], cost[order]
    total, outside = 0.0, []
    for p in pieces:
        if not p["transmissions"] or not p["deliveries"]:
            continue
        d = p["deliveries"] / p["transmissions"]
        if not dens[0] <= d <= dens[-1]:
            outside.append((p["t0_s"], p["t1_s"], round(d, 1)))
        total += p["deliveries"] * float(np.interp(d, dens, cost)) * 1e-6
    return {"channel_s": total, "outside": outside}


def _list_of(kind, low):
    """An argparse type: a comma-separated list of numbers of ``kind``, each at least ``low``."""
    def parse(text: str):
        try:
            out = [kind(x) for x in text.split(",")]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of {kind.__name__}s") from None
        if any(x < low for x in out):
            raise argparse.ArgumentTypeError(f"{text!r}: every value must be at least {low}")
        return out
    return parse


def _positive(text: str) -> float:
    v = _list_of(float, 0.1)(text)
    if len(v) != 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not one number")
    return v[0]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=_list_of(int, 2), default="1000,10000")
    ap.add_argument("--duration", type=_positive, default=60.0, help="the swarm run's simulated seconds (>= 0.1)")
    ap.add_argument("--still-duration", type=_positive, default=10.0, help="each still-channel run's (>= 0.1)")
    ap.add_argument("--shrink", type=_list_of(float, 0.1), default="1.0,1.25,1.5,1.8",
                    help="spacings of the still runs, as divisors of the workload's (>= 0.1)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--one", nargs=3, help=argparse.SUPPRESS)
    ap.add_argument("--one-swarm", nargs=2, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.one or a.one_swarm:
        from cosim.runs.bench import POINT, measure, workload_config

        if a.one:
            n, d, s = int(a.one[0]), float(a.one[1]), float(a.one[2])
            print(json.dumps({"shrink": s, **measure(still_config(n, d, s), n)}))
            return 0
        n, d = int(a.one_swarm[0]), float(a.one_swarm[1])
        totals, untime = timed_parts()
        try:
            row = measure(workload_config("swarm", n, d, sets=POINT), n, segment_s=PIECE_S)
        finally:
            untime()
        print(json.dumps({**row, "parts": {label: round(totals.get(label, 0.0), 3) for *_, label in PARTS}}))
        return 0
    for n in a.agents:
        still = [one_still(n, a.still_duration, s) for s in a.shrink]
        swarm = one_swarm(n, a.duration)
        b = bound(swarm["segments"], still)
        out = {"agents": n, "still": [{k: s[k] for k in ("shrink", "wall_s", "sim_s", "transmissions", "deliveries",
                                                         "us_per_delivery", "realtime_factor", "peak_rss_mb")}
                                      for s in still],
               "swarm_wall_s": swarm["wall_s"], "swarm_deliveries": swarm["deliveries"],
               "swarm_realtime_factor": swarm["realtime_factor"], **b, "channel_s": round(b["channel_s"], 2),
               "channel_realtime_factor": round(a.duration / b["channel_s"], 3),
               "rest_s": round(swarm["wall_s"] - b["channel_s"], 2),
               "pieces": [{k: p[k] for k in ("t0_s", "t1_s", "wall_s", "transmissions", "deliveries")}
                          for p in swarm["segments"]], "parts": swarm["parts"]}
        if a.json:
            print(json.dumps(out))
            continue
        print(f"N = {n}: the channel alone, agents still, {a.still_duration:g} s simulated per run")
        print(f"{'shrink':>7} {'deliveries/tx':>14} {'us/delivery':>12} {'real time':>10} {'peak MB':>8}")
        for s in out["still"]:
            print(f"{s['shrink']:>7g} {s['deliveries'] / s['transmissions']:>14.1f} {s['us_per_delivery']:>12.3f} "
                  f"{s['realtime_factor']:>9.2f}x {s['peak_rss_mb']:>8.0f}")
        print(f"the swarm workload, {a.duration:g} s: {swarm['wall_s']:.1f} s ({swarm['realtime_factor']:.2f}x real "
              f"time), {swarm['deliveries']:,} deliveries")
        print(f"the channel alone for those deliveries: {b['channel_s']:.1f} s ({out['channel_realtime_factor']:.2f}x "
              f"real time); the rest of the run: {out['rest_s']:.1f} s")
        print(f"1x real time allows {a.duration:g} s, 4x {a.duration / 4:g} s")
        print("the swarm run's parts (s; indented: inside the part above):")
        for label, sec in swarm["parts"].items():
            print(f"  {label:<52} {sec:>8.2f}")
        if b["outside"]:
            print(f"pieces outside the measured densities (t0, t1, deliveries/tx): {b['outside']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
