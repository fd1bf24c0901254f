"""What the model's arithmetic alone costs in the swarm workload: the floor under any engine that
keeps the fixed-seed files bit for bit.

    python tools/arithmetic_floor.py [--agents 1000] [--duration 60] [--json]
    python tools/arithmetic_floor.py --compiled [--venv DIR]

The swarm workload of ``cosim bench`` is run once with counters around the three places where
the paper's formulas are evaluated per link: the gradient term rho(r) (eq. 10 as printed: four
``**``, one ``exp`` and one ``sqrt`` per link, with the link's distance by ``hypot`` and the
direction's ``sqrt(1 + r)``), the reception probability a(r) of every candidate link (one ``**``,
one ``exp``, the distance by ``hypot``) and the receiver's measured quality of every delivered
link (``q ** (10 ** (-X / 10))``: two ``**``). Each elementwise function's cost per element is
timed on arrays of the size the run uses, before and after the run (the least of 5 medians of 40
calls each time); the floor of a term is its
count times the cost of its calls. These are the libm calls whose last bits every fixed-seed
file depends on: no rewrite into products may replace them without changing every file, so no
engine with these files can be cheaper than their sum. Prints the counts, the costs and the
floor, its share of the time that 1x and 4x real time allow, and how many of 200,000 results of
each numpy function differ from the C library's own (ctypes; 0 here: a compiled loop calling the
library computes the same bits).

``--compiled`` (needs the package index once): makes a virtual environment with numba (default
``~/.cache/cosim-peer/numba-<version>``; numba is not a dependency of cosim) and times two
kernels against the numpy code they replace, on data shaped like one control tick and one
beacon window at 1000 agents: the gradient term fused into one compiled loop (the same libm
calls), and a window's table writes (each link's arrived pending beacon into its entry, the new
beacon pending). Prints the times and whether the results are equal to the bit.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
import venv
from pathlib import Path

import numpy as np

NUMBA_VERSION = "0.68.1"

#: per term, the elementwise calls of one evaluation (``**`` counted as pow)
TERMS = {
    "rho": {"pow": 4, "exp": 1, "sqrt": 2, "hypot": 1},  # gradient: rho(r), the distance, sqrt(1 + r)
    "a": {"pow": 1, "exp": 1, "hypot": 1},  # a(r) of every candidate link and its distance
    "measure": {"pow": 2},  # q ** (10 ** (-X / 10)) of every delivered link
}


def count_run(n: int, duration: float, seed: int = 0) -> dict:
    """Run the swarm workload with counters on rho(r), a(r) and the measured quality."""
    import cosim.engines.des.radio.medium as med
    import cosim.models.step as step
    from cosim.engines.des.radio.receivers import RssiReceiver  # the swarm workload's receiver
    from cosim.runs.bench import POINT, workload_config
    from cosim.runs.runner import run_experiment

    counts = {"rho": 0, "a": 0, "measure": 0}
    rho0, a0, measure0 = step.rho_printed, med.reception_probability, RssiReceiver.measure

    def rho(r, p):
        counts["rho"] += np.size(r)
        return rho0(r, p)

    def a(r, p):
        counts["a"] += np.size(r)
        return a0(r, p)

    def measure(self, g, l0, l1, delivered, kind):
        out = measure0(self, g, l0, l1, delivered, kind)
        counts["measure"] += len(out[0])
        return out

    cfg = workload_config("swarm", n, duration, seed, POINT)
    step.rho_printed, med.reception_probability, RssiReceiver.measure = rho, a, measure
    try:
        with tempfile.TemporaryDirectory(prefix="cosim-floor-") as tmp:
            t0 = time.perf_counter()
            info = run_experiment(cfg, Path(tmp))
            wall = time.perf_counter() - t0
    finally:
        step.rho_printed, med.reception_probability, RssiReceiver.measure = rho0, a0, measure0
    pc = info["packet_counts"]
    return {"agents": n, "sim_s": info["sim_time_s"], "wall_s": wall, "counts": counts,
            "candidates": pc["candidates"], "delivered": pc["delivered"], "quality": cfg.receiver.quality}


def element_costs(size: int = 35_000, calls: int = 40, rounds: int = 5) -> dict:
    """ns per element of each elementwise function on arrays of ``size``: the median of ``calls``
    calls, the least of ``rounds`` such medians (the least disturbed by whatever else the machine
    runs: a floor should not be raised by noise)."""
    rng = np.random.default_rng(0)
    r = np.abs(rng.normal(30.0, 15.0, size))
    q = rng.uniform(0.9, 1.0, size)
    x = rng.normal(0.0, 1.0, size)
    ops = {"pow": lambda: q ** x, "exp": lambda: np.exp(-r), "sqrt": lambda: np.sqrt(r),
           "hypot": lambda: np.hypot(r, q)}
    out = dict.fromkeys(ops, np.inf)
    for _ in range(rounds):
        for name, f in ops.items():
            ts = []
            for _ in range(calls):
                t0 = time.perf_counter()
                f()
                ts.append(time.perf_counter() - t0)
            out[name] = min(out[name], float(np.median(ts)) / size * 1e9)
    return out


def libm_mismatches(values: int = 200_000, seed: int = 0, funcs: dict | None = None) -> dict:
    """How many of ``values`` results of each numpy function differ from the C library's own
    (called through ctypes), on arguments like the model's: a(r)'s and rho's ``exp``, ``r ** 5.0``,
    ``r ** 3.0``, ``10 ** x`` and ``q ** y`` for ``pow``, ``sqrt``, ``hypot``. 0 everywhere: numpy's
    calls are the library's to the bit, and a compiled loop calling the library keeps the files.
    ``funcs`` replaces numpy's functions by name (to show that a difference is seen)."""
    import ctypes
    import ctypes.util

    libm = ctypes.CDLL(ctypes.util.find_library("m") or "libm.so.6")
    rng = np.random.default_rng(seed)
    r = np.abs(rng.normal(30.0, 15.0, values))
    q = rng.uniform(0.0, 1.0, values)
    y = rng.normal(0.0, 1.0, values)
    mine = {"exp": np.exp, "pow": np.power, "sqrt": np.sqrt, "hypot": np.hypot, **(funcs or {})}
    cases = {"exp": ("exp", (-1e-5 * 3.0 * (r / 5.0) ** 3.0,)), "pow r^5": ("pow", (r, np.full(values, 5.0))),
             "pow r^3": ("pow", (r, np.full(values, 3.0))), "pow 10^x": ("pow", (np.full(values, 10.0), y)),
             "pow q^y": ("pow", (q, y)), "sqrt": ("sqrt", (r,)), "hypot": ("hypot", (r, y))}
    out = {}
    for label, (name, args) in cases.items():
        f = getattr(libm, name)
        f.restype = ctypes.c_double
        f.argtypes = [ctypes.c_double] * len(args)
        want = np.fromiter((f(*a) for a in zip(*(a.tolist() for a in args))), float, values)
        out[label] = int(np.count_nonzero(mine[name](*args) != want))
    return out


def floor(run: dict, costs: dict) -> dict:
    """Seconds of each term's libm calls, their sum, and its share of 1x and 4x real time."""
    terms = {k: run["counts"][k] * sum(m * costs[f] for f, m in TERMS[k].items()) * 1e-9 for k in TERMS}
    total = sum(terms.values())
    sim = run["sim_s"]
    return {"terms_s": terms, "total_s": total, "share_of_run": total / run["wall_s"],
            "share_of_1x": total / sim, "share_of_4x": total / (sim / 4.0)}


_KERNELS = r'''
import json, math, time
import numpy as np
from numba import njit

def median_us(f, reps):
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter(); f(); ts.append(time.perf_counter() - t0)
    return float(np.median(ts)) * 1e6

# the gradient term: the paper's constants, 1000 agents, 35,000 links (one control tick)
b, v, r0 = 1e-5 * (2.0 ** 2.0 - 1.0), 3.0, 5.0
rng = np.random.default_rng(1)
m, L = 1000, 35_000
qx, qy = rng.uniform(0, 800, m), rng.uniform(0, 800, m)
ri = np.sort(rng.integers(0, m, L))
px, py = qx[ri] + rng.normal(0, 30, L), qy[ri] + rng.normal(0, 30, L)

def grad_numpy():
    dx = qx.take(ri) - px; dy = qy.take(ri) - py
    r = np.hypot(dx, dy)
    num = -b * v * r ** (v + 2) - b * v * r0**2 * r**v + r0 ** (v + 2)
    rho = num * np.exp(-b * (r / r0) ** v) / np.sqrt((r * r + r0 * r0) ** 3)
    s_ = np.sqrt(1.0 + r)
    return np.bincount(ri, rho * (dx / s_), m), np.bincount(ri, rho * (dy / s_), m)

@njit
def grad_kernel(qx, qy, ri, px, py, m, b, v, r0):
    zx = np.zeros(m); zy = np.zeros(m)
    for k in range(len(ri)):
        i = ri[k]
        dx = qx[i] - px[k]; dy = qy[i] - py[k]
        r = math.hypot(dx, dy)
        num = -b * v * r ** (v + 2) - b * v * r0**2 * r**v + r0 ** (v + 2)
        rho = num * math.exp(-b * (r / r0) ** v) / math.sqrt((r * r + r0 * r0) ** 3.0)
        s_ = math.sqrt(1.0 + r)
        zx[i] += rho * (dx / s_); zy[i] += rho * (dy / s_)
    return zx, zy

t0 = time.perf_counter(); got = grad_kernel(qx, qy, ri, px, py, m, b, v, r0); compile_s = time.perf_counter() - t0
want = grad_numpy()
out = {"gradient": {"links": L, "numpy_us": median_us(grad_numpy, 30),
                    "compiled_us": median_us(lambda: grad_kernel(qx, qy, ri, px, py, m, b, v, r0), 30),
                    "first_call_s": compile_s, "equal": bool(all(np.array_equal(x, y) for x, y in zip(got, want)))}}

# a window's table writes: 14,000 links of 1000 beacons into a store of 60,000 slots of 8 numbers
S, K, NB = 60_000, 14_000, 1000
pending0, entry0 = rng.random((S, 8)), rng.random((S, 8))
sl = np.sort(rng.choice(np.arange(1, S), K, replace=False))
tx = np.sort(rng.integers(0, NB, K))
per, t, t_rx, measured = rng.random((NB, 8)), rng.random(K), rng.random(K), rng.random(K)
row = np.dtype((np.void, 64))

def put_rows(a, idx, vals):
    a.view(row).reshape(-1)[idx] = np.ascontiguousarray(vals).view(row).reshape(-1)

def writes_numpy(pending, entry):
    block = np.take(per, tx, axis=0)
    block[:, 0] = t_rx; block[:, 6] = measured
    prev = np.take(pending, sl, axis=0)
    arrived = prev[:, 0] <= t
    put_rows(entry, sl[arrived], np.compress(arrived, prev, axis=0))
    put_rows(pending, sl, block)

@njit
def writes_kernel(pending, entry, per, tx, sl, t, t_rx, measured):
    for k in range(len(sl)):
        s = sl[k]
        if pending[s, 0] <= t[k]:
            for f in range(8):
                entry[s, f] = pending[s, f]
        for f in range(8):
            pending[s, f] = per[tx[k], f]
        pending[s, 0] = t_rx[k]; pending[s, 6] = measured[k]

p1, e1, p2, e2 = pending0.copy(), entry0.copy(), pending0.copy(), entry0.copy()
writes_numpy(p1, e1); writes_kernel(p2, e2, per, tx, sl, t, t_rx, measured)

def timed(f):
    ts = []
    for _ in range(100):
        p, e = pending0.copy(), entry0.copy()
        t0 = time.perf_counter(); f(p, e); ts.append(time.perf_counter() - t0)
    return float(np.median(ts)) * 1e6

out["window_writes"] = {"links": K, "numpy_us": timed(writes_numpy),
                        "compiled_us": timed(lambda p, e: writes_kernel(p, e, per, tx, sl, t, t_rx, measured)),
                        "equal": bool(np.array_equal(p1, p2) and np.array_equal(e1, e2))}
print(json.dumps(out))
'''


def numba_python(root: Path) -> Path:
    """The interpreter of a virtual environment with numba and this numpy (made on first use)."""
    py = root / "bin" / "python"
    if not py.exists():
        print(f"installing numba=={NUMBA_VERSION} into {root} (once)", file=sys.stderr)
        venv.create(root, with_pip=True)
        subprocess.run([str(py), "-m", "pip", "install", "-q", f"numba=={NUMBA_VERSION}", f"numpy=={np.__version__}"],
                       check=True)
    return py


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--json", action="store_true", help="one JSON line instead of the table")
    ap.add_argument("--compiled", action="store_true", help="time the two compiled kernels (numba, in a venv)")
    ap.add_argument("--venv", type=Path, default=Path.home() / ".cache" / "cosim-peer" / f"numba-{NUMBA_VERSION}")
    a = ap.parse_args(argv)
    if a.agents < 2 or a.duration <= 0:
        print("arithmetic_floor: --agents >= 2 and --duration > 0", file=sys.stderr)
        return 2
    if a.compiled:
        out = subprocess.run([str(numba_python(a.venv)), "-c", _KERNELS], check=True, capture_output=True, text=True)
        res = json.loads(out.stdout.strip().splitlines()[-1])
        if a.json:
            print(json.dumps(res))
            return 0
        for name, r in res.items():
            print(f"{name} ({r['links']:,} links): numpy {r['numpy_us']:.0f} us, compiled {r['compiled_us']:.0f} us "
                  f"({r['numpy_us'] / r['compiled_us']:.2f}x), equal to the bit: {r['equal']}")
        return 0
    before = element_costs()  # timed before and after the run: the least of each
    run = count_run(a.agents, a.duration)
    after = element_costs()
    costs = {k: min(before[k], after[k]) for k in before}
    fl = floor(run, costs)
    if a.json:
        print(json.dumps({**run, "ns_per_element": costs, "libm_mismatches": libm_mismatches(), **fl}))
        return 0
    c = run["counts"]
    mism = libm_mismatches()
    print(f"swarm, N = {run['agents']}, {run['sim_s']:g} s simulated: {run['wall_s']:.1f} s wall (counters on), "
          f"{run['delivered']:,} deliveries, {run['candidates']:,} candidate links, receiver quality {run['quality']}")
    print("ns per element: " + ", ".join(f"{k} {v:.2f}" for k, v in costs.items()))
    for k, calls in TERMS.items():
        print(f"  {k:8s} {c[k]:>13,} evaluations x ({', '.join(f'{m} {f}' for f, m in calls.items())}): "
              f"{fl['terms_s'][k]:.2f} s")
    print("numpy against the C library, 200,000 values each, results that differ: "
          + ", ".join(f"{k} {v}" for k, v in mism.items()))
    print(f"floor {fl['total_s']:.2f} s: {fl['share_of_run']:.0%} of this run, {fl['share_of_1x']:.0%} of what 1x real "
          f"time allows, {fl['share_of_4x']:.0%} of 4x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
