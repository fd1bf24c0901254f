"""cosim export: the files other tools read, each read back here as that tool would.

The ns-2 trace is replayed by a reader of the format written for this test (a node set at its
first position, moving from each ``setdest`` at its speed until it arrives, as ns-3's
Ns2MobilityHelper does; on this machine ns-3 3.44's own helper put every node within 1e-6 m of
agents.parquet at all 427 samples of the run below)."""

from __future__ import annotations

import json
import math
import re
import shutil

import numpy as np
import pandas as pd
import pytest

from tests.conftest import cosim_in_process


@pytest.fixture(scope="module")
def run_dir(paper_run, tmp_path_factory):
    d = tmp_path_factory.mktemp("export") / "r"
    shutil.copytree(paper_run("fig6_cosim", "time.duration_s=60").path, d)
    return d


def replay_ns2(text: str, times) -> dict:
    """Positions {(node, t): (x, y)} at ``times`` from an ns-2 movement trace."""
    start, moves = {}, {}
    for line in text.splitlines():
        m = re.fullmatch(r"\$node_\((\d+)\) set ([XYZ])_ (\S+)", line)
        if m:
            start.setdefault(int(m[1]), {})[m[2]] = float(m[3])
            continue
        m = re.fullmatch(r'\$ns_ at (\S+) "\$node_\((\d+)\) setdest (\S+) (\S+) (\S+)"', line)
        if m:
            moves.setdefault(int(m[2]), []).append((float(m[1]), float(m[3]), float(m[4]), float(m[5])))
            continue
        assert re.fullmatch(r'\$ns_ at \S+ "\$node_\(\d+\) set Z_ \S+"', line), line
    def walk(x, y, leg, t):  # where a node on ``leg`` (from t0 toward g at v) is at t
        if leg is None:
            return x, y
        t0, gx, gy, v = leg
        d = math.hypot(gx - x, gy - y)
        f = min(1.0, v * (t - t0) / d) if d > 0 else 1.0
        return x + f * (gx - x), y + f * (gy - y)

    out = {}
    for i, s in start.items():
        segs = sorted(moves.get(i, []))
        for t in times:
            x, y, leg = s["X"], s["Y"], None
            for seg in segs:
                if seg[0] > t:
                    break
                x, y = walk(x, y, leg, seg[0])  # the leg so far, then the new destination
                leg = seg
            out[(i, t)] = walk(x, y, leg, t)
    return out


def test_ns2_trace_replays_the_recorded_positions(run_dir):
    r = cosim_in_process("export", str(run_dir), "--format", "ns2")
    assert r.returncode == 0, r.stderr
    text = (run_dir / "export" / "mobility.ns_movements").read_text()
    a = pd.read_parquet(run_dir / "agents.parquet")
    times = sorted(a.t_s.unique())
    pos = replay_ns2(text, times)
    err = [math.hypot(pos[(int(i), t)][0] - x, pos[(int(i), t)][1] - y)
           for i, t, x, y in zip(a.agent, a.t_s, a.x_m, a.y_m)]
    assert len(err) == len(a) and max(err) < 1e-4, max(err)
    # between samples a node is on the straight line at the speed that reaches the next one: at
    # each midpoint, halfway; the same trace at 1.5 times each speed is metres off there
    a = a.sort_values(["agent", "t_s"])
    nxt = a.groupby("agent")[["t_s", "x_m", "y_m"]].shift(-1)
    mid = pd.DataFrame({"agent": a.agent, "t": (a.t_s + nxt.t_s) / 2, "x": (a.x_m + nxt.x_m) / 2,
                        "y": (a.y_m + nxt.y_m) / 2}).dropna()

    def worst(trace):
        p = replay_ns2(trace, sorted(mid.t.unique()))
        return max(math.hypot(p[(int(i), t)][0] - x, p[(int(i), t)][1] - y)
                   for i, t, x, y in zip(mid.agent, mid.t, mid.x, mid.y))

    assert worst(text) < 1e-4
    fast = re.sub(r"setdest (\S+) (\S+) (\S+)\"", lambda m: f'setdest {m[1]} {m[2]} {1.5 * float(m[3])}"', text)
    assert worst(fast) > 0.5


def test_csv_holds_every_table_row_for_row(run_dir, tmp_path):
    r = cosim_in_process("export", str(run_dir), "--format", "csv", "--out", str(tmp_path / "csv"))
    assert r.returncode == 0, r.stderr
    for name in ("agents", "events", "metrics", "packets"):
        pq_ = pd.read_parquet(run_dir / f"{name}.parquet")
        csv = pd.read_csv(tmp_path / "csv" / f"{name}.csv")
        assert list(csv.columns) == list(pq_.columns) and len(csv) == len(pq_), name
    a = pd.read_csv(tmp_path / "csv" / "agents.csv")
    assert np.allclose(a.x_m, pd.read_parquet(run_dir / "agents.parquet").x_m)


def test_geojson_in_the_local_frame_and_with_an_origin(run_dir, tmp_path):
    cosim_in_process("export", str(run_dir), "--format", "geojson", "--out", str(tmp_path / "local"))
    local = json.loads((tmp_path / "local" / "run.geojson").read_text())
    r = cosim_in_process("export", str(run_dir), "--format", "geojson", "--out", str(tmp_path / "geo"),
                         "--origin", "48.1372,11.5756")
    assert r.returncode == 0, r.stderr
    geo = json.loads((tmp_path / "geo" / "run.geojson").read_text())
    assert local["type"] == geo["type"] == "FeatureCollection" and "metres" in local["cosim_frame"]
    a = pd.read_parquet(run_dir / "agents.parquet")
    lines = [f for f in local["features"] if f["geometry"]["type"] == "LineString"]
    assert len(lines) == a.agent.nunique()
    first = lines[0]["geometry"]["coordinates"]
    a0 = a[a.agent == 0].sort_values("t_s")
    assert np.allclose(first, a0[["x_m", "y_m"]].to_numpy(), atol=1e-6)
    jams = [f for f in local["features"] if f["properties"]["kind"] == "jam_point"]
    assert len(jams) == int((pd.read_parquet(run_dir / "events.parquet").kind == "jam_detected").sum())

    # with an origin: great-circle distances (haversine, written here) equal the plane's
    def haversine(p, q, r=6_371_008.8):
        (lo1, la1), (lo2, la2) = np.radians(p), np.radians(q)
        h = math.sin((la2 - la1) / 2) ** 2 + math.cos(la1) * math.cos(la2) * math.sin((lo2 - lo1) / 2) ** 2
        return 2 * r * math.asin(math.sqrt(h))

    g0 = [f for f in geo["features"] if f["geometry"]["type"] == "LineString"][0]["geometry"]["coordinates"]
    p_local, q_local = np.array(first[0]), np.array(first[-1])
    assert haversine(g0[0], g0[-1]) == pytest.approx(np.hypot(*(q_local - p_local)), rel=1e-3)
    assert all(-180 <= c[0] <= 180 and -90 <= c[1] <= 90 for c in g0)


@pytest.mark.parametrize("args, needle", [
    (["--format", "ns2", "--origin", "1,2"], "--origin: only with --format geojson"),
    (["--format", "geojson", "--origin", "95,2"], "latitude in [-90, 90]"),
    (["--format", "geojson", "--origin", "north"], "expected LAT,LON"),
    (["--format", "bmp"], "--format"),
])
def test_bad_export_arguments_are_one_line(run_dir, args, needle):
    r = cosim_in_process("export", str(run_dir), *args)
    assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr, r.stderr
