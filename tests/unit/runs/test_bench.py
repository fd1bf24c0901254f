"""cosim bench prints and writes its numbers; the workloads are what they claim; waypoint mobility."""

import json
import pathlib

import numpy as np
import pandas as pd
import pytest

from cosim.analysis.load import load_run
from cosim.runs.bench import SPACING_M, workload_config
from cosim.runs.runner import run_experiment
from tests.conftest import cosim_in_process

ROOT = pathlib.Path(__file__).resolve().parents[3]
KEYS = {"workload", "agents", "wall_s", "sim_s", "transmissions", "deliveries", "us_per_delivery", "control_ticks",
        "peak_rss_mb", "receptions", "us_per_reception", "beacon_groups", "beacons_alone", "beacon_reads"}


@pytest.mark.slow
def test_bench_json_lines_and_parquet(tmp_path):
    out = tmp_path / "b.parquet"
    # the command in this process; each of its runs is still a subprocess of its own
    r = cosim_in_process("bench", "--agents", "7,12", "--duration-s", "2", "--json", "--out", out, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    rows = [json.loads(line) for line in r.stdout.splitlines()]
    assert [(x["workload"], x["agents"]) for x in rows] == [("comm-unit-disk", 7), ("comm-unit-disk", 12),
                                                            ("swarm", 7), ("swarm", 12)]
    for x in rows:
        assert KEYS <= set(x) and x["sim_s"] == 2.0 and x["wall_s"] > 0 and x["peak_rss_mb"] > 10
        assert x["us_per_delivery"] == pytest.approx(x["wall_s"] / x["deliveries"] * 1e6, rel=1e-3, abs=1e-4)
    assert rows[0]["control_ticks"] == 0 and rows[2]["control_ticks"] == 7 * 20  # 10 Hz control for 2 s
    df = pd.read_parquet(out)
    assert len(df) == 4 and KEYS <= set(df.columns)


@pytest.mark.slow
def test_bench_table_and_bad_agents(tmp_path):
    r = cosim_in_process("bench", "--workload", "swarm", "--agents", "7", "--duration-s", "2", "--repeat", "2",
                         "--segments", "1", "--out", tmp_path / "b.parquet", cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "median of 2 run(s) per point" in r.stdout and "us_per_delivery" in r.stdout
    assert r.stdout.count("every 1 s simulated") == 2 and "known_jam_pairs" in r.stdout
    seg = pd.read_parquet(tmp_path / "b.parquet").segments.iloc[0]
    assert [(x["t0_s"], x["t1_s"]) for x in seg] == [(0.0, 0.0), (0.0, 1.0), (1.0, 2.0)]
    r = cosim_in_process("bench", "--segments", "0", cwd=ROOT)
    assert r.returncode == 2 and "--segments" in r.stderr and "Traceback" not in r.stderr
    r = cosim_in_process("bench", "--agents", "7,x", cwd=ROOT)
    assert r.returncode == 2 and "--agents" in r.stderr
    r = cosim_in_process("bench", "--workload", "swarm,ns3", cwd=ROOT)
    assert r.returncode == 2 and "--workload 'swarm,ns3'" in r.stderr


def test_segments_cut_the_run_and_change_nothing_in_it():
    """--segments: the pieces tile the run (their deliveries and transmissions add up to the run's), and the probe
    that takes them changes no count, not even how the beacons were grouped."""
    from cosim.engines.des.engine import DesEngine
    from cosim.runs.bench import run_one

    plain = DesEngine.sample
    row = run_one("swarm", 30, 5.0, segment_s=2)
    assert DesEngine.sample is plain  # the probe is gone after the run
    seg = row["segments"]
    assert [(x["t0_s"], x["t1_s"]) for x in seg] == [(0.0, 0.0), (0.0, 2.0), (2.0, 4.0), (4.0, 5.0)]
    assert sum(x["deliveries"] for x in seg) == row["deliveries"] > 0
    assert sum(x["transmissions"] for x in seg) == row["transmissions"] > 0
    assert 0 < sum(x["wall_s"] for x in seg) <= row["wall_s"]
    again = run_one("swarm", 30, 5.0)
    assert "segments" not in again
    for k in (
        "transmissions",
        "deliveries",
        "receptions",
        "admitted",
        "beacon_groups",
        "beacons_alone",
        "beacon_reads",
    ):
        assert again[k] == row[k], k


def test_comm_sinr_workload_costs_per_evaluated_reception(tmp_path):
    from cosim.runs.bench import run_one

    row = run_one("comm-sinr", 20, 2.0)
    assert row["receptions"] >= row["deliveries"] > 0
    assert row["us_per_reception"] == pytest.approx(row["wall_s"] / row["receptions"] * 1e6, rel=1e-3, abs=1e-4)
    cfg = workload_config("comm-sinr", 20, 2.0)
    assert cfg.medium.channel == "sinr" and cfg.medium.mac == "csma" and cfg.beacon.period_s == 0.1


def test_comm_workload_is_what_it_claims(tmp_path):
    cfg = workload_config("comm-unit-disk", 30, 5.0)
    assert cfg.medium.channel == "unit_disk" and cfg.medium.unit_disk_range_m == 100.0
    assert cfg.beacon.period_s == 0.1 and cfg.beacon.size_bytes == 30 and cfg.mobility.speed_mps == 10.0
    assert cfg.max_delay_s(1000.0) == 0.0  # no delay
    run_experiment(cfg, tmp_path)
    run = load_run(tmp_path)
    a = run.agents
    assert a.x_m.between(0, 300).all() and a.y_m.between(0, 300).all()
    speed = np.hypot(a.vx_mps, a.vy_mps)
    assert np.allclose(speed[a.t_s > 0], 10.0)
    pc = run.info["packet_counts"]
    assert pc["transmissions"] == pytest.approx(30 * 5.0 / 0.1, abs=30)  # every node, every 0.1 s
    assert pc["admitted"] == pc["delivered"]  # no loss inside the disk, every delivery admitted


def test_swarm_workload_density():
    cfg = workload_config("swarm", 400, 1.0)
    q = np.array(cfg.swarm.positions_m)
    d = np.hypot(*(q[:, None] - q[None]).transpose(2, 0, 1))
    inner = (
        (q[:, 0] > 3 * SPACING_M)
        & (q[:, 0] < q[:, 0].max() - 3 * SPACING_M)
        & (q[:, 1] > 3 * SPACING_M)
        & (q[:, 1] < q[:, 1].max() - 3 * SPACING_M)
    )
    nb = ((d <= 63.646) & (d > 0)).sum(1)[inner]
    assert 16 <= nb.mean() <= 24  # about 20 neighbours in range away from the edges
    assert cfg.time.control_period_s == 0.1 and cfg.beacon.period_s == 0.1 and len(cfg.jamming.areas) == 1


FAKE_NS3 = """
import json, sys
n, d = int(sys.argv[1]), float(sys.argv[2])
print(json.dumps({"agents": n, "wall_s": 0.5, "deliveries": 1000, "us_per_delivery": 500.0, "transmissions": 10}))
"""


@pytest.mark.slow  # (real subprocesses)
def test_compare_ns3_alternates_and_prints_the_ratio(tmp_path, monkeypatch):
    """The plumbing, with a stand-in for ns-3's side (the tests never need ns-3): each point runs
    cosim's static comm-sinr, then the ns-3 side, and the ratio is ns-3's us per delivery over
    cosim's. The cosim side is a real run: its nodes do not move."""
    import cosim.cli.bench as cb
    import cosim.runs.ns3_side as side

    (tmp_path / "fake_ns3.py").write_text(FAKE_NS3)
    monkeypatch.setattr(cb, "NS3_SIDE", (str(tmp_path / "fake_ns3.py"),))
    monkeypatch.setattr(side, "ns3_available", lambda: True)
    r = cosim_in_process("bench", "--workload", "comm-sinr", "--agents", "6", "--duration-s", "1",
                         "--compare-ns3", "--json", cwd=ROOT)
    assert r.returncode == 0, r.stderr
    row = json.loads(r.stdout.splitlines()[-1])
    assert row["agents"] == 6 and row["ns3"]["us_per_delivery"] == 500.0 and row["cosim"]["deliveries"] > 0
    r = cosim_in_process("bench", "--workload", "comm-sinr", "--agents", "6", "--duration-s", "1",
                         "--compare-ns3", cwd=ROOT)
    assert "ratio = ns-3 / cosim" in r.stdout
    last = r.stdout.strip().splitlines()[-1].split()
    assert last[0] == "6" and float(last[2]) == 500.0 and float(last[3]) == pytest.approx(
        500.0 / float(last[1]), abs=0.0051)  # (the table rounds the ratio to 2 decimals)


def test_the_static_comm_sinr_holds_its_nodes_still(tmp_path):
    from cosim.cli.bench import STATIC_SINR

    cfg = workload_config("comm-sinr", 6, 2.0, sets=STATIC_SINR)
    run_experiment(cfg, tmp_path / "r")
    ag = load_run(tmp_path / "r").agents
    start = np.asarray(cfg.swarm.positions_m)
    last = ag[ag.t_s == ag.t_s.max()].sort_values("agent")[["x_m", "y_m"]].to_numpy()
    assert np.array_equal(last, start)


def test_compare_ns3_refuses_other_workloads_and_a_missing_ns3(monkeypatch):
    import cosim.runs.ns3_side as side

    r = cosim_in_process("bench", "--workload", "swarm", "--compare-ns3", cwd=ROOT)
    assert r.returncode == 2 and "--compare-ns3" in r.stderr and "Traceback" not in r.stderr
    monkeypatch.setattr(side, "ns3_available", lambda: False)
    r = cosim_in_process("bench", "--workload", "comm-sinr", "--compare-ns3", cwd=ROOT)
    assert r.returncode == 2 and "ns-3 is not installed" in r.stderr


@pytest.mark.slow
def test_the_swarm_flies_multirotors_and_set_overrides_any_workload_key(tmp_path):
    """The swarm workload is flown by multirotor vehicles; ``--set`` changes a key of the workloads' configs
    (the JSON row says which), and a bad key or value is one line naming the workload and the override."""
    from cosim.runs.bench import run_one

    assert workload_config("swarm", 30, 1.0).vehicle.model == "multirotor"
    point = workload_config("swarm", 30, 1.0, sets=('vehicle.model="point"',))
    assert point.vehicle.model == "point" and point.swarm == workload_config("swarm", 30, 1.0).swarm
    flown, held = run_one("swarm", 12, 1.0), run_one("swarm", 12, 1.0, sets=("vehicle.model=point",))
    assert "sets" not in flown and held["sets"] == ["vehicle.model=point"]
    assert flown["transmissions"] == held["transmissions"] == 12 * 10  # the same beacons, other flights
    for bad, said in (("vehicle.modl=1", "unknown key 'vehicle.modl'"), ("vehicle.model=1", "vehicle.model")):
        r = cosim_in_process("bench", "--workload", "swarm", "--agents", "7", "--set", bad,
                             "--out", tmp_path / "b.parquet", cwd=ROOT)
        assert r.returncode == 2 and f"--workload swarm, --set {bad}" in r.stderr and said in r.stderr
        assert "Traceback" not in r.stderr and not (tmp_path / "b.parquet").exists()
    r = cosim_in_process("bench", "--workload", "comm-sinr", "--compare-ns3", "--set", "seed=1", cwd=ROOT)
    assert r.returncode == 2 and "--set" in r.stderr and "--compare-ns3" in r.stderr
    r = cosim_in_process("bench", "--workload", "comm-sinr", "--compare-ns3", "--out", tmp_path / "c.parquet", cwd=ROOT)
    assert r.returncode == 2 and "--out: not with --compare-ns3" in r.stderr and not (tmp_path / "c.parquet").exists()
