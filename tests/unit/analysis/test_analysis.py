"""Loaders, recomputed metrics, figures, and the plot/compare commands."""

import pathlib

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from cosim.analysis.figures import (
    animate,
    plot_connectivity,
    plot_delivery,
    plot_jam_knowledge,
    plot_metrics,
    plot_run,
    plot_snapshots,
    plot_trajectories,
)
from cosim.analysis.load import find_runs, load_run, load_runs
from cosim.analysis.metrics import delivery_by_distance, jam_learning, link_delivery, recompute_metrics
from cosim.config import load_config
from cosim.runs.runner import run_experiment
from tests.conftest import cosim_in_process

ROOT = pathlib.Path(__file__).resolve().parents[3]
FIG6C = ROOT / "experiments/paper/fig6_cosim.toml"
FIG6 = ROOT / "experiments/paper/fig6.toml"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A short co-simulated Fig 6 (with detections) for two seeds, and lockstep Fig 6."""
    root = tmp_path_factory.mktemp("runs")
    out = {}
    for seed in (1, 2):
        out[f"des{seed}"] = root / f"des-seed{seed}"
        run_experiment(load_config(FIG6C, ["time.duration_s=120", f"seed={seed}"]), out[f"des{seed}"])
    out["ls"] = root / "ls"
    run_experiment(load_config(FIG6, ["time.duration_s=120"]), out["ls"])
    out["root"] = root
    return out


def test_load_run_typed_and_partial(runs, tmp_path):
    run = load_run(runs["des1"])
    assert set(run.tables) == {"agents", "events", "metrics", "packets"}
    assert isinstance(run.events.kind.dtype, pd.CategoricalDtype)
    assert run.agents.t_s.dtype == np.float64 and run.agents.agent.dtype == np.int32
    assert run.config["name"] == "fig6_cosim"
    ls = load_run(runs["ls"])
    assert "packets" not in ls.tables
    with pytest.raises(AttributeError, match="no packets.parquet"):
        _ = ls.packets
    with pytest.raises(FileNotFoundError):
        load_run(tmp_path)


def test_load_many_runs_with_filters(runs):
    assert len(find_runs(runs["root"])) == 3
    m = load_runs(runs["root"], "metrics", params=["seed", "engine"])
    assert set(m.engine) == {"des", "lockstep"} and len(m) == 3 * 121
    only = load_runs(runs["root"], "metrics", where={"engine": "des", "seed": 2}, t_min=10, t_max=20)
    assert set(only.run) == {str(runs["des2"])} and only.t_s.between(10, 20).all() and len(only) == 11
    pk = load_runs(runs["root"], "packets", agents=[3], columns=["t_tx_s", "src", "delivered"], t_max=5.0)
    assert set(pk.src) == {3} and pk.t_tx_s.max() <= 5.0 and list(pk.columns[:3]) == ["t_tx_s", "src", "delivered"]
    assert load_runs(runs["root"], "metrics", where={"seed": 99}).empty


@pytest.mark.parametrize("name", ["des1", "ls"])
def test_recomputed_metrics_equal_the_file(runs, name):
    run = load_run(runs[name])
    re = recompute_metrics(run)
    m = run.metrics
    for c in re.columns:
        np.testing.assert_allclose(re[c].to_numpy(float), m[c].to_numpy(float), rtol=0, atol=1e-12, err_msg=c)


def test_link_and_distance_delivery(runs):
    """On a real run: every packet is counted once, per link and per distance bin."""
    run = load_run(runs["des1"])
    pk = run.packets
    ld = link_delivery(run)
    assert ld.sent.sum() == len(pk) and ld.delivered.sum() == pk.delivered.sum()
    one = ld[(ld.src == 0) & (ld.dst == 1)].iloc[0]
    mine = pk[(pk.src == 0) & (pk.dst == 1)]
    assert (one.sent, one.delivered) == (len(mine), mine.delivered.sum())
    d = delivery_by_distance(run)
    assert d.n.sum() == len(pk) and d.delivered.sum() == pk.delivered.sum()
    assert (d[d.link == "inside"].delivered == 0).all()


def _synthetic_run(rows, a_factor=0.5):
    """A Run whose packets the test writes itself (distance, class, delivered)."""
    from cosim.analysis.load import Run

    pk = pd.DataFrame(rows, columns=["src", "dst", "distance_m", "jammed", "inside", "delivered"])
    pk["p_receive"] = -1.0  # never to be read as the model: the analysis must compute a(r) itself
    pk["admitted"] = pk.delivered
    pk["delay_s"] = np.where(pk.delivered, 0.001, np.nan)
    cfg = {"channel": {}, "jamming": {"a_factor": a_factor, "g_factor": 0.5}}
    return Run(pathlib.Path("."), {"config": cfg}, {"packets": pk})


@pytest.mark.slow  # a new interpreter's imports
def test_clopper_pearson_is_scipys_exact_interval_and_a_run_imports_neither_scipy_stats_nor_networkx():
    import subprocess
    import sys

    from scipy import stats

    from cosim.analysis.metrics import clopper_pearson

    for n in (1, 2, 7, 20, 100, 20_000):
        for k in sorted({0, 1, n // 3, n - 1, n}):
            for c in (0.9, 0.95, 0.99):
                lo, hi = clopper_pearson(k, n, c)
                ci = stats.binomtest(k, n).proportion_ci(c, method="exact")  # root-finding: to ~1e-7
                assert lo == pytest.approx(ci.low, rel=1e-6, abs=1e-12) and hi == pytest.approx(ci.high, rel=1e-6)
                a = (1 - c) / 2  # the beta quantiles, written out
                assert lo == (0.0 if k == 0 else pytest.approx(stats.beta.ppf(a, k, n - k + 1), rel=1e-12))
                assert hi == (1.0 if k == n else pytest.approx(stats.beta.ppf(1 - a, k + 1, n - k), rel=1e-12))
    # what a run, its figures and a sweep import leaves scipy.stats and networkx out (about a second
    # and a third of one of every cosim process's start)
    code = (
        "import sys, cosim.cli.commands, cosim.runs.runner, cosim.engines.des.engine, cosim.analysis.figures,"
        " cosim.analysis.sweep, cosim.runs.sweep; print([m for m in ('scipy.stats', 'networkx') if m in sys.modules])"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.stdout.strip() == "[]", r.stderr


def test_delivery_by_distance_against_counts_and_formulas_the_test_sets():
    from scipy.stats import beta

    rows = [(0, 1, 12.0, False, False, k < 37) for k in range(100)]  # bin 10-20 m: 37 of 100
    rows += [(1, 0, 33.0, True, False, k < 5) for k in range(20)]  # a jammed link at 33 m: 5 of 20
    rows += [(2, 0, 15.0, False, True, False) for _ in range(10)]  # an end inside an area
    d = delivery_by_distance(_synthetic_run(rows)).set_index(["link", "distance_lo_m"])
    unj = d.loc[("unjammed", 10.0)]
    assert (unj.n, unj.delivered, unj.ratio) == (100, 37, 0.37)
    # Clopper-Pearson from the beta quantiles, written out
    assert unj.ci_low == pytest.approx(beta.ppf(0.025, 37, 64), rel=1e-9)
    assert unj.ci_high == pytest.approx(beta.ppf(0.975, 38, 63), rel=1e-9)
    a = lambda r: np.exp(-1e-5 * 3.0 * (r / 5.0) ** 3)  # noqa: E731  the paper's a(r), default constants
    assert unj.model_mean == pytest.approx(a(12.0), rel=1e-12)
    jam = d.loc[("jammed", 30.0)]
    assert (jam.n, jam.delivered) == (20, 5) and jam.model_mean == pytest.approx(0.5 * a(33.0), rel=1e-12)
    assert d.loc[("inside", 10.0)].model_mean == 0.0
    # the same table with a wrong attenuation in the config gives a different model: the column is not the log's
    d2 = delivery_by_distance(_synthetic_run(rows, a_factor=0.25)).set_index(["link", "distance_lo_m"])
    assert d2.loc[("jammed", 30.0)].model_mean == pytest.approx(0.25 * a(33.0), rel=1e-12)


def test_jam_learning_table(runs):
    run = load_run(runs["des1"])
    jl = jam_learning(run)
    assert len(jl) == (run.events.kind == "jam_learned").sum() > 0
    assert (jl.t_learned_s >= jl.t_detected_s).all()
    np.testing.assert_allclose(jl.latency_s, jl.t_learned_s - jl.t_detected_s, atol=1e-9)
    assert (jl.hops >= 1).all()


def is_image(path: pathlib.Path, min_bytes=15_000, min_px=(400, 250)):
    """A real image: at least min_px and min_bytes at 150 dpi (scaled to the dpi the tests draw at)."""
    from cosim.analysis.plotting import _OPTS

    f = _OPTS["dpi"] / 150
    min_bytes, min_px = min_bytes * f * f, (min_px[0] * f, min_px[1] * f)
    data = path.read_bytes()
    assert len(data) >= min_bytes, (path, len(data))
    with Image.open(path) as im:
        assert im.size[0] >= min_px[0] and im.size[1] >= min_px[1], im.size
        return im.format


@pytest.mark.slow
def test_every_figure_is_a_real_image(runs, tmp_path):
    run = load_run(runs["des1"])
    for fn in (plot_trajectories, plot_metrics, plot_delivery, plot_jam_knowledge, plot_connectivity):
        path, data = fn(run, tmp_path)
        assert is_image(path) == "PNG"
        assert len(data) > 0
    path, links = plot_snapshots(run, tmp_path, at=[0, 30, 60, 119])
    assert is_image(path) == "PNG" and set(links.t_s) == {0.0, 30.0, 60.0, 119.0}
    path, frames = animate(run, tmp_path, max_frames=20)
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == len(frames) == 20


@pytest.mark.slow
def test_plotted_series_equal_recomputed_metrics(runs, tmp_path):
    run = load_run(runs["des1"])
    _, plotted = plot_metrics(run, tmp_path)
    re = recompute_metrics(run)
    np.testing.assert_allclose(plotted.J_n, re.J_n, atol=1e-12)
    np.testing.assert_allclose(plotted.r_n, re.r_n, atol=1e-12)
    _, conn = plot_connectivity(run, tmp_path)
    assert (conn.n_links.to_numpy() == re.n_links.to_numpy()).all()
    _, links = plot_snapshots(run, tmp_path, at=[60])
    assert len(links) == re.set_index("t_s").loc[60.0, "n_links"]


@pytest.mark.slow
def test_plot_run_writes_all(runs, monkeypatch):
    from cosim.analysis import figures

    monkeypatch.setattr(figures.animate, "__defaults__", (12, 12))  # 12 frames: the GIF is made, quicker
    made = plot_run(runs["des2"], at=[0, 60], animate_gif=True)
    assert set(made) == {
        "trajectories",
        "snapshots",
        "metrics",
        "connectivity",
        "delivery",
        "jam_knowledge",
        "animation",
    }
    assert all(p.parent == runs["des2"] / "figures" and p.exists() for p in made.values())


def cosim(*args):
    """``cosim ARGS`` through cosim.cli.main in this process (the command's code, without a new
    interpreter's second of imports)."""
    return cosim_in_process(*args, cwd=ROOT)


@pytest.mark.slow
def test_cli_plot_and_compare(runs, tmp_path):
    r = cosim("plot", runs["ls"], "--at", "0,50,100")
    assert r.returncode == 0, r.stderr
    assert (runs["ls"] / "figures" / "snapshots.png").exists()
    out = tmp_path / "cmp.png"
    r = cosim("compare", runs["ls"], runs["des1"], "--out", out)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert "stop rule (s)" in lines[0] and "delivery ratio" in lines[0] and "jam learning latency (s)" in lines[0]
    assert lines[1].lstrip().startswith("fig6 [lockstep, seed 0]") and lines[2].lstrip().startswith(
        "fig6_cosim [des, seed 1]"
    )
    assert is_image(out) == "PNG"
    r = cosim("plot", tmp_path)
    assert r.returncode == 2 and "not a run folder" in r.stderr
    r = cosim("plot", runs["ls"], "--at", "soon")
    assert r.returncode == 2 and "--at" in r.stderr


def test_snapshot_times_come_from_the_runs_events(runs):
    from cosim.analysis.figures import default_times
    from cosim.analysis.load import load_run

    run = load_run(runs["des1"])
    picks = dict((label, t) for t, label in default_times(run))
    ts = np.sort(run.agents.t_s.unique())
    det = run.events[run.events.kind == "jam_detected"]

    def snap(t):
        return float(ts[np.argmin(np.abs(ts - t))])

    assert len(det) > 1  # the fixture's run meets the jammer
    assert picks["first jam detection"] == snap(det.t_s.min())
    assert picks["last jam detection"] == snap(det.t_s.max())
    assert picks["end"] == ts[-1]
    iso = run.agents.groupby("t_s").isolated.sum()
    most = [label for label in picks if label.startswith("most isolated")]
    assert most and picks[most[0]] == snap(iso.idxmax())
    times = [t for t, _ in default_times(run)]
    assert times == sorted(set(times))
    if run.info["stop_rule_first_met_s"] is not None:
        assert picks["arrival (stop rule)"] == snap(run.info["stop_rule_first_met_s"])


@pytest.mark.slow
def test_plot_formats_dpi_and_mathtext(runs, tmp_path):
    import shutil

    import matplotlib

    from cosim.analysis.figures import plot_run

    d = tmp_path / "r"
    shutil.copytree(runs["ls"], d)
    from cosim.analysis.figures import plot_metrics
    from cosim.analysis.plotting import _OPTS

    small = plot_run(d, fmt="png", dpi=20)["metrics"]  # every figure once; one figure for the rest
    w_small = int.from_bytes(small.read_bytes()[16:20], "big")
    run = load_run(d)
    big = plot_metrics(run, d / "figures")[0]  # at the tests' 50 dpi
    w_big = int.from_bytes(big.read_bytes()[16:20], "big")
    assert _OPTS["dpi"] == 50 and abs(w_big / w_small - 2.5) < 0.05, (w_small, w_big)
    old_fmt = _OPTS["fmt"]
    try:
        _OPTS["fmt"] = "pdf"
        assert plot_metrics(run, d / "figures")[0].read_bytes()[:5] == b"%PDF-"
        _OPTS["fmt"] = "svg"
        with matplotlib.rc_context({"svg.fonttype": "none"}):  # keep the text as text to read it
            svg = plot_metrics(run, d / "figures")[0].read_text()
    finally:
        _OPTS["fmt"] = old_fmt
    assert "Average communication quality" in svg
    import re

    # every J_n is mathtext (the SVG keeps the source in comments): "$J_n$", never the plain "J_n"
    assert "$J_n$" in svg and not re.search(r"(?<!\$)J_n", svg)
    (d / "figures" / "snapshots.png").unlink()
    r = cosim("plot", d, "--format", "png", "--dpi", "30")
    assert r.returncode == 0 and (d / "figures" / "snapshots.png").is_file()
    r = cosim("plot", d, "--format", "bmp")
    assert r.returncode == 2 and "--format" in r.stderr


@pytest.mark.slow  # a 120 s run
def test_summary_is_the_same_through_every_loader(tmp_path):
    """summary() read a lazily loaded Run's table dict before anything was loaded: 0 detections
    and NaN latency through cosim.load and cosim.run, the right numbers through load_run."""
    import cosim
    from cosim.analysis.metrics import summary

    run = cosim.run(ROOT / "experiments/paper/fig6_cosim.toml", out=tmp_path / "r",
                    overrides={"time.duration_s": 120.0})
    eager = summary(load_run(tmp_path / "r"))
    assert eager["detections"] > 0 and eager["jam_latency_mean_s"] == eager["jam_latency_mean_s"]  # not NaN
    for lazy in (run, cosim.load(tmp_path / "r")):
        assert summary(lazy) == eager
