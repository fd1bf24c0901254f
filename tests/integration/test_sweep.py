"""Sweeps on a real Dask LocalCluster (worker processes, loopback) and on the embedded default."""

import json
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time

import pandas as pd
import pytest

from cosim.config import ConfigError
from cosim.runs.sweep import run_sweep
from cosim.runs.sweep_file import expand, load_sweep, run_seed
from tests.conftest import cosim_in_process

ROOT = pathlib.Path(__file__).resolve().parents[2]
SMOKE = ROOT / "experiments/sweeps/smoke.toml"


def write_sweep(tmp_path, body, name="t"):
    f = tmp_path / f"{name}.toml"
    f.write_text(f'name = "{name}"\nbase = "{ROOT / "experiments/paper/fig6_cosim.toml"}"\n' + body)
    return f


def test_expand_grid_ranges_and_seeds(tmp_path):
    f = write_sweep(tmp_path, 'seed = 5\nseeds = 3\n[grid]\n"beacon.period_s" = [0.2, 0.5]\n'
                              '"medium.latency_s" = { start = 0.0, stop = 0.02, num = 3 }\n')
    sw, base, bp = load_sweep(f)
    tasks = expand(sw, base, bp, tmp_path / "out")
    assert len(tasks) == 2 * 3 * 3
    assert len({t.key for t in tasks}) == len(tasks) and len({t.seed for t in tasks}) == len(tasks)
    t = tasks[0]
    assert t.key.startswith("beacon.period_s=0.2/medium.latency_s=0.0/seed=")
    # seeds depend only on (sweep seed, replicate, point): adding points changes none of them
    assert t.seed == run_seed(5, 0, {"beacon.period_s": 0.2, "medium.latency_s": 0.0})
    f2 = write_sweep(tmp_path, 'seed = 5\nseeds = 3\n[grid]\n"beacon.period_s" = [0.2, 0.5, 1.0]\n'
                               '"medium.latency_s" = { start = 0.0, stop = 0.02, num = 3 }\n', "t2")
    sw2, base2, bp2 = load_sweep(f2)
    seeds2 = {x.key: x.seed for x in expand(sw2, base2, bp2, tmp_path / "out")}
    assert all(seeds2[x.key] == x.seed for x in tasks)


def test_grid_into_a_list_set_for_every_run(tmp_path):
    """Regression: a [set] list written into by a grid key must not be shared between runs."""
    f = write_sweep(tmp_path, '[set]\n"jamming.areas" = [{ kind = "disc", center_m = [50.0, 50.0], radius_m = 25.0 }]\n'
                              '[grid]\n"jamming.areas.0.radius_m" = [10.0, 20.0, 30.0]\n')
    sw, base, bp = load_sweep(f)
    tasks = expand(sw, base, bp, tmp_path / "out")
    assert [t.config["jamming"]["areas"][0]["radius_m"] for t in tasks] == [10.0, 20.0, 30.0]
    assert sw.set["jamming.areas"][0]["radius_m"] == 25.0


def test_cases_vary_keys_together_crossed_with_the_grid(tmp_path):
    f = write_sweep(tmp_path, 'seeds = 2\n[[cases]]\n"beacon.period_s" = 0.2\n"receiver.entry_timeout_s" = 0.5\n'
                              '[[cases]]\n"beacon.period_s" = 1.0\n"receiver.entry_timeout_s" = 2.5\n'
                              '[grid]\n"medium.latency_s" = [0.0, 0.01, 0.02]\n')
    sw, base, bp = load_sweep(f)
    tasks = expand(sw, base, bp, tmp_path / "out")
    assert len(tasks) == 2 * 3 * 2
    pairs = {(t.config["beacon"]["period_s"], t.config["receiver"]["entry_timeout_s"]) for t in tasks}
    assert pairs == {(0.2, 0.5), (1.0, 2.5)}  # together, never crossed
    assert tasks[0].key.startswith("beacon.period_s=0.2/receiver.entry_timeout_s=0.5/medium.latency_s=0.0/seed=")
    assert {t.config["medium"]["latency_s"] for t in tasks} == {0.0, 0.01, 0.02}


@pytest.mark.parametrize(
    "body,needle",
    [
        ('[[cases]]\n"beacon.period_s" = 0.2\n[grid]\n"beacon.period_s" = [0.1]\n', "also in \\[grid\\]"),
        ('[[cases]]\n"beacon.period_s" = 0.2\n[[cases]]\n"medium.latency_s" = 0.0\n', "every case sets the same"),
        ('[grid]\n"beacon.perod_s" = [0.1]\n', "beacon.perod_s"),
        ('[grid]\n"beacon.period_s" = [-1.0]\n', "beacon.period_s"),
        ('[grid]\n"beacon.period_s" = []\n', "no values"),
        ('[grid]\n"beacon.period_s" = { start = 0.1, stop = 1.0 }\n', "exactly one of step or num"),
        ("seeds = 0\n", "seeds"),
        ("speed = 1\n", "unknown key 'speed'"),
    ],
)
def test_bad_sweep_files(tmp_path, body, needle):
    with pytest.raises(ConfigError, match=needle if "\\" in needle else needle.replace(".", r"\.")):
        f = write_sweep(tmp_path, body)
        sw, base, bp = load_sweep(f)
        expand(sw, base, bp, tmp_path / "out")


def test_a_bad_value_the_base_file_does_not_hold_names_what_gave_it(tmp_path):
    f = write_sweep(tmp_path, '[set]\n"time.duration_s" = -2.0\n[grid]\n"beacon.period_s" = [0.1]\n')
    sw, base, bp = load_sweep(f)
    with pytest.raises(ConfigError, match=r"with grid point \{'beacon.period_s': 0.1\}, the sweep's \[set\] "
                                          r"time.duration_s: time.duration_s: Input should be greater than 0"):
        expand(sw, base, bp, tmp_path / "out")
    with pytest.raises(ConfigError, match=r", --set time.duration_s=-1: time.duration_s: Input should be greater"):
        expand(sw, base, bp, tmp_path / "out", ["time.duration_s=-1"])
    sw, base, bp = load_sweep(write_sweep(tmp_path, '[grid]\n"beacon.period_s" = [-0.1]\n', name="g"))
    with pytest.raises(ConfigError) as exc:  # a grid value: the grid point is named, not the --set
        expand(sw, base, bp, tmp_path / "out2", ["time.duration_s=2.0"])
    assert "[set]" not in str(exc.value) and "--set" not in str(exc.value), str(exc.value)
    assert "with grid point {'beacon.period_s': -0.1}: beacon.period_s:" in str(exc.value)


def check_summary_against_runs(out: pathlib.Path, df: pd.DataFrame, params=("beacon.period_s",)):
    from cosim.analysis.load import config_value

    for _, row in df.iterrows():
        run = out / row["run"]
        info = json.loads((run / "run.json").read_text())
        for k in params:  # the run really ran its own grid point
            assert config_value(info["config"], k) == row[k]
        assert info["status"] == row["status"] == "complete"
        assert info["seed"] == row["seed"]
        assert info["stop_rule_first_met_s"] == (None if pd.isna(row["stop_rule_s"]) else row["stop_rule_s"])
        assert info["event_counts"].get("jam_detected", 0) == row["detections"]
        m = pd.read_parquet(run / "metrics.parquet")
        assert m.J_n.iloc[-1] == row["final_J_n"] and m.J_n.min() == row["min_J_n"]
        pc = info["packet_counts"]
        assert pc["delivered_in_range"] / pc["candidates_in_range"] == row["delivery_ratio"]


@pytest.mark.slow
def test_smoke_sweep_on_a_local_cluster_with_a_failing_run(tmp_path):
    from distributed import LocalCluster

    out = tmp_path / "sweep"
    sw, base, bp = load_sweep(SMOKE)
    tasks = expand(sw, base, bp, out)
    # make one run fail for real: its folder cannot be created (a file is in the way)
    bad = pathlib.Path(tasks[1].out)
    bad.parent.mkdir(parents=True)
    bad.write_text("in the way")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster:
        df = run_sweep(SMOKE, out, scheduler=cluster.scheduler_address, quiet=True)
    assert len(df) == 4
    failed = df[df.status == "failed"]
    assert failed.run.tolist() == [tasks[1].key] and failed.error.iloc[0]
    check_summary_against_runs(out, df[df.status == "complete"])
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["status"] == "complete" and meta["failed"] == 1 and meta["executor"].startswith("tcp://127.0.0.1")
    # resume: the failed run is rerun once its obstacle is gone; complete runs are not touched
    bad.unlink()
    stamps = {t.key: (pathlib.Path(t.out) / "run.json").stat().st_mtime_ns for t in tasks if t.key != tasks[1].key}
    df2 = run_sweep(SMOKE, out, workers=1, resume=True, quiet=True)
    assert (df2.status == "complete").all() and len(df2) == 4
    for key, ns in stamps.items():
        assert (out / key / "run.json").stat().st_mtime_ns == ns, f"{key} was redone"
    check_summary_against_runs(out, df2)
    with pytest.raises(ConfigError, match="--resume"):
        run_sweep(SMOKE, out, quiet=True)
    # the sweep as a typed hive dataset: partitions are numbers, filters open only matching runs
    import pyarrow.dataset as pds

    from cosim.analysis.sweep import plot_sweep, sweep_dataset

    plot_sweep(out)  # its figures must not get in the way of dataset discovery
    d = sweep_dataset(out, "metrics")
    t = d.to_table(filter=pds.field("beacon.period_s") == 0.2)
    assert str(t.schema.field("beacon.period_s").type) == "double" and str(t.schema.field("seed").type) == "int64"
    mine = [tk for tk in tasks if dict(tk.params)["beacon.period_s"] == 0.2]
    rows = sum(len(pd.read_parquet(pathlib.Path(tk.out) / "metrics.parquet")) for tk in mine)
    assert set(t.column("beacon.period_s").to_pylist()) == {0.2} and t.num_rows == rows > 0
    assert set(t.column("seed").to_pylist()) == {tk.seed for tk in mine}
    whole = pds.dataset(out, format="parquet", partitioning="hive", exclude_invalid_files=True)
    assert not any("_figures" in f for f in whole.files)  # pyarrow skips the sweep's figures folder


@pytest.mark.slow
def test_default_executor_and_a_killed_worker(tmp_path):
    """The embedded default; then a worker killed mid-run on a cluster: its run is redone elsewhere."""
    out = tmp_path / "default"
    tiny = write_sweep(tmp_path, 'seeds = 2\n[set]\n"time.duration_s" = 2.0\n"logging.packets" = "counters"\n', "tiny")
    df = run_sweep(tiny, out, quiet=True)
    assert len(df) == 2 and (df.status == "complete").all()
    assert json.loads((out / "sweep.json").read_text())["executor"] == f"local:{os.cpu_count()}"
    from distributed import Client, LocalCluster

    text = 'seeds = 3\n[set]\n"time.duration_s" = 300.0\n"logging.packets" = "counters"\n'
    long = write_sweep(tmp_path, text, "long")
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0"
        ) as cluster,
        Client(cluster) as client,
    ):
        result = {}
        th = threading.Thread(
            target=lambda: result.update(
                df=run_sweep(long, tmp_path / "killed", scheduler=cluster.scheduler_address, quiet=True)
            )
        )
        th.start()
        deadline = time.time() + 60
        while time.time() < deadline and not any(client.processing().values()):
            time.sleep(0.1)
        time.sleep(1.0)
        pids = client.run(os.getpid)
        busy = [w for w, tasks in client.processing().items() if tasks]
        os.kill(pids[busy[0]], signal.SIGKILL)
        th.join(timeout=240)
    df = result["df"]
    assert len(df) == 3 and (df.status == "complete").all()


@pytest.mark.slow
def test_cli_sweep_and_plot(tmp_path):
    out = tmp_path / "s"
    r = subprocess.run(
        [sys.executable, "-m", "cosim.cli", "sweep", str(SMOKE), "--out", str(out), "--workers", "2"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert r.returncode == 0, r.stderr
    assert "4 runs: 4 complete, 0 failed" in r.stdout
    summary = pd.read_parquet(out / "summary.parquet")
    k = int(summary.reached.sum())
    assert f"outcome: arrived {k}/4" in r.stdout and "detections median" in r.stdout
    assert f"median arrival {summary.stop_rule_s.dropna().median():.1f} s" in r.stdout or k == 0
    # the rest through cosim.cli.main in this process (the same code, without a new interpreter)
    r = cosim_in_process("plot", out, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert (out / "_figures" / "sweep.png").stat().st_size > 15_000
    r = cosim_in_process("sweep", SMOKE, "--out", out, cwd=ROOT)
    assert r.returncode == 2 and "--resume" in r.stderr and "Traceback" not in r.stderr
    r = cosim_in_process("sweep", SMOKE, "--out", out, "--workers", "2", "--scheduler", "tcp://127.0.0.1:1", cwd=ROOT)
    assert r.returncode == 2 and "exclude each other" in r.stderr


def test_summary_columns_are_typed_with_or_without_finished_runs(tmp_path):
    from cosim.recording.sweep_summary import SUMMARY_TYPES, SummaryWriter
    from cosim.runs.outcomes import SUMMARY_COLUMNS

    grid = {"beacon.period_s": [0.2, 0.5], "sharing.flood_ttl": [1, 2]}
    empty = pd.read_parquet(SummaryWriter(tmp_path / "a", list(grid), SUMMARY_COLUMNS, grid).merge())
    row = {
        "beacon.period_s": 0.2,
        "sharing.flood_ttl": 2,
        "run": "x",
        "rep": 0,
        "seed": 7,
        "status": "complete",
        "error": None,
        "wall_time_s": 1.0,
        "sim_time_s": 3.0,
        "stop_rule_s": None,
        "reached": False,
        "detections": 0,
        "packets_sent": 10,
        "agents_lost": None,
        "detections_outside": 0,
    }
    w = SummaryWriter(tmp_path / "b", list(grid), SUMMARY_COLUMNS, grid)
    w.add(row)
    full = pd.read_parquet(w.merge())
    assert dict(empty.dtypes.astype(str)) == dict(full.dtypes.astype(str))
    assert str(full["sharing.flood_ttl"].dtype) == "Int64" and str(full["beacon.period_s"].dtype) == "float64"
    assert str(full.agents_lost.dtype) == "Int64" and full.agents_lost.isna().all()
    for c, t in SUMMARY_TYPES.items():
        if t == "string":
            assert pd.api.types.is_string_dtype(full[c]) and pd.api.types.is_string_dtype(empty[c]), c
        else:
            assert str(full[c].dtype) == t, (c, full[c].dtype)
    both = pd.concat([empty, full])
    assert str(both.detections.dtype) == "Int64" and str(both.reached.dtype) == "boolean"


def test_nullable_integer_columns_stay_integers(paper_run):
    run = paper_run("fig6_cosim", "time.duration_s=80")
    ev = run.events
    assert str(ev.peer.dtype) == "Int32" and str(ev.hops.dtype) == "Int32"
    learned = ev[ev.kind == "jam_learned"]
    assert len(learned) and learned.hops.notna().all() and ev[ev.kind == "isolated"].peer.isna().all()


def test_summary_statistics(tmp_path):
    from cosim.analysis.sweep import summarise

    df = pd.DataFrame(
        {
            "k": [1, 1, 1, 1, 2, 2],
            "status": ["complete"] * 5 + ["failed"],
            "reached": [True, True, False, True, False, False],
            "stop_rule_s": [100.0, 110.0, None, 120.0, None, None],
            "detections": [1, 2, 3, 4, 0, 0],
            "delivery_ratio": [0.9] * 6,
        }
    )
    s = summarise(df, ["k"]).set_index("k")
    assert s.loc[1, "runs"] == 4 and s.loc[1, "success_rate"] == 0.75
    assert s.loc[1, "success_low"] < 0.75 < s.loc[1, "success_high"]
    assert s.loc[1, "time_to_destination_s"] == 110.0 and s.loc[1, "time_low_s"] < 110 < s.loc[1, "time_high_s"]
    assert s.loc[2, "failed"] == 1 and s.loc[2, "success_rate"] == 0.0


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=pytest.mark.slow) if n == "campaign_isolation" else n  # 10,240 configs
        for n in sorted(p.stem for p in (ROOT / "experiments/sweeps").glob("*.toml"))
    ],
)
def test_shipped_sweeps_expand_into_valid_runs(tmp_path, name):
    sw, base, bp = load_sweep(ROOT / "experiments/sweeps" / f"{name}.toml")
    tasks = expand(sw, base, bp, tmp_path)  # every run config is validated here
    n_points = 1
    for v in sw.grid.values():
        n_points *= len(v)
    assert len(tasks) == n_points * sw.seeds
    assert (name != "smoke") or len(tasks) <= 8
    assert (name != "campaign_isolation") or (len(tasks) >= 10_000 and sw.keep == "summary")


def test_summary_is_streamed_in_parts_and_merged_one_part_at_a_time(tmp_path):
    from cosim.recording.sweep_summary import SummaryWriter
    from cosim.runs.outcomes import SUMMARY_COLUMNS

    w = SummaryWriter(
        tmp_path,
        ["beacon.period_s"],
        SUMMARY_COLUMNS,
        {"beacon.period_s": [0.2, 0.5]},
        flush_rows=7,
        flush_s=1e9,
        merge_s=1e9,
    )
    for k in range(50):
        w.add(
            {
                "beacon.period_s": [0.2, 0.5][k % 2],
                "run": f"r{k:03d}",
                "status": "complete" if k % 5 else "failed",
                "detections": k,
            }
        )
        assert len(w.buffer) < 7  # never more than one part's rows in memory
    assert w.n_parts == 7 and len(list((tmp_path / "_summary_parts").glob("part-*.parquet"))) == 7
    df = pd.read_parquet(w.merge())
    assert df.run.tolist() == [f"r{k:03d}" for k in range(50)]  # in the order they finished
    assert str(df.detections.dtype) == "Int64" and str(df["beacon.period_s"].dtype) == "float64"
    assert w.rows == 50 and w.failed == 10
    # a merge makes the parts since the last one one chunk: later merges open chunks, not parts
    assert not list((tmp_path / "_summary_parts").glob("part-*")) and w.n_chunks == 1
    for k in range(50, 60):
        w.add({"beacon.period_s": 0.2, "run": f"r{k:03d}", "status": "complete", "detections": k})
    df = pd.read_parquet(w.merge())
    assert w.n_chunks == 2 and len(list((tmp_path / "_summary_parts").glob("chunk-*.parquet"))) == 2
    assert df.run.tolist() == [f"r{k:03d}" for k in range(60)] and df.detections.tolist() == list(range(60))
    assert pd.read_parquet(w.merge()).run.tolist() == df.run.tolist()  # nothing new: the same summary
    again = SummaryWriter(tmp_path, ["beacon.period_s"], SUMMARY_COLUMNS, {"beacon.period_s": [0.2, 0.5]})
    assert not list((tmp_path / "_summary_parts").iterdir())  # a new invocation starts its parts anew
    assert len(pd.read_parquet(again.merge())) == 0


@pytest.mark.slow
def test_keep_summary_leaves_counters_only_and_resumes_without_rerunning(tmp_path):
    f = write_sweep(
        tmp_path,
        'seed = 3\nseeds = 3\nkeep = "summary"\n[set]\n"time.duration_s" = 20.0\n"logging.packets" = "counters"\n',
    )
    out = tmp_path / "out"
    df = run_sweep(f, out, workers=2, quiet=True)
    assert len(df) == 3 and (df.status == "complete").all() and df.packets_sent.notna().all()
    for run in df.run:
        assert sorted(p.name for p in (out / run).iterdir()) == ["row.json", "run.json"]
    stamps = {run: (out / run / "run.json").stat().st_mtime_ns for run in df.run}
    df2 = run_sweep(f, out, workers=1, resume=True, quiet=True)
    assert sorted(df2.run) == sorted(df.run) and all(
        (out / r / "run.json").stat().st_mtime_ns == ns for r, ns in stamps.items()
    )
    assert json.loads((out / "sweep.json").read_text())["skipped_complete"] == 3
    # each such folder says why it has no tables, to `cosim validate` and to the readers
    from cosim.analysis.load import TablesDropped, load_run, load_runs

    run0 = out / df.run.iloc[0]
    assert "tables_dropped" in json.loads((run0 / "run.json").read_text())
    r = cosim_in_process("validate", run0)
    assert r.returncode == 0 and 'keep = "summary"' in r.stdout and "row.json" in r.stdout, r.stdout + r.stderr
    with pytest.raises(TablesDropped, match="no tables to load"):
        load_run(run0)
    with pytest.warns(UserWarning, match="skipped 3"):
        got = load_runs(out, "metrics")
    assert got.empty and all('keep = "summary"' in why for why in got.attrs["skipped"].values())


def _script(tmp_path, body: str) -> pathlib.Path:
    sweep = write_sweep(tmp_path, 'seeds = 1\n[set]\n"time.duration_s" = 1.0\n"logging.packets" = "counters"\n', "tiny")
    f = tmp_path / "my_sweep.py"
    f.write_text(
        "import cosim\nprint('top level ran')\n"
        + body.replace("SWEEP", repr(str(sweep))).replace("OUT", repr(str(tmp_path / "out")))
    )
    return f


@pytest.mark.slow
def test_a_script_calling_sweep_at_its_top_level_is_refused_before_any_worker_starts(tmp_path):
    """A local cluster's workers are new interpreters that run the main script's top level again
    (Python's spawn start method): unguarded, each would start a sweep of its own. The call is
    refused at once with the line to put under the guard; no worker ran the script."""
    f = _script(tmp_path, "summary = cosim.sweep(SWEEP, out=OUT, workers=2, quiet=True)\n")
    r = subprocess.run([sys.executable, str(f)], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert r.returncode != 0
    last = r.stderr.strip().splitlines()[-1]
    assert f"{f}, line 3" in last and 'if __name__ == "__main__":' in last, r.stderr
    assert "Nanny" not in r.stderr and "bootstrapping" not in r.stderr
    assert r.stdout.count("top level ran") == 1
    assert not (tmp_path / "out").exists()
    # a function the top level calls is at the top level too
    f = _script(tmp_path, "def main():\n    cosim.sweep(SWEEP, out=OUT, workers=1, quiet=True)\n\nmain()\n")
    r = subprocess.run([sys.executable, str(f)], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert r.returncode != 0 and f"{f}, line 6" in r.stderr.strip().splitlines()[-1], r.stderr


@pytest.mark.slow
def test_a_script_calling_sweep_under_the_main_guard_runs(tmp_path):
    f = _script(
        tmp_path,
        "def main():\n    return cosim.sweep(SWEEP, out=OUT, workers=1, quiet=True)\n\n"
        "if '__main__' == __name__:\n    print(len(main()), 'runs')\n",
    )
    r = subprocess.run([sys.executable, str(f)], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("1 runs") == 1  # (the worker ran the unguarded print again: Python's spawn)
    assert (tmp_path / "out" / "summary.parquet").is_file()


def test_unguarded_call_looks_at_the_scripts_own_top_level(tmp_path, monkeypatch):
    """Inside the guard (either way round) or in code that is not the script's (typed after it ran,
    python -i): no refusal; outside it: the script and the line."""
    import types

    from cosim.runs.main_guard import unguarded_call

    script = tmp_path / "s.py"
    script.write_text(
        "x = 1\nif __name__ == '__main__':\n    y = 2\n    z = 3\nw = 4\nif '__main__' == __name__: v = 5\n"
    )
    main = types.ModuleType("__main__")
    main.__file__ = str(script)
    monkeypatch.setitem(sys.modules, "__main__", main)

    def at(line: int, filename: str = str(script)):
        main.found = None
        exec(compile("\n" * (line - 1) + "found = unguarded_call()", filename, "exec"), vars(main))
        return main.found

    main.unguarded_call = unguarded_call
    assert at(1) == (str(script), 1) and at(5) == (str(script), 5)
    assert at(3) is None and at(4) is None and at(6) is None
    assert at(1, "<stdin>") is None
    # python -m of a script module: spawned workers import it again by name, so it is refused;
    # python -m of a package (python -m cosim: its __main__): they do not, so it is not
    main.__spec__ = types.SimpleNamespace(name="tools.s")
    assert at(1) == (str(script), 1)
    main.__spec__ = types.SimpleNamespace(name="cosim.__main__")
    assert at(1) is None


@pytest.mark.slow  # (real processes or a full tmpfs: CI runs it; the quick suite skips it)
def test_two_sweeps_in_one_python_process_both_run(tmp_path):
    # the first sweep of a process imports distributed inside dask.config.set; its exit used to
    # drop distributed's defaults, and the second sweep failed with KeyError: 'comm'
    import subprocess
    import sys

    from tests.conftest import PAPER

    (tmp_path / "s.toml").write_text(
        f'name = "s"\nbase = "{PAPER / "fig6.toml"}"\nseeds = 2\n[set]\n"time.duration_s" = 2.0\n')
    # the second is given as a dict, with [[cases]] and an override: both become summary columns
    as_dict = {"name": "d", "base": str(PAPER / "fig6_cosim.toml"), "seeds": 1, "set": {"time.duration_s": 2.0},
               "cases": [{"beacon.period_s": 0.5, "receiver.entry_timeout_s": 1.0},
                         {"beacon.period_s": 1.0, "receiver.entry_timeout_s": 1.2}]}
    code = ("import cosim\n"
            "if __name__ == '__main__':\n"
            f"    cosim.sweep({str(tmp_path / 's.toml')!r}, out={str(tmp_path)!r} + '/s0', workers=1)\n"
            f"    cosim.sweep({as_dict!r}, out={str(tmp_path)!r} + '/s1', workers=1,\n"
            "                overrides=['medium.latency_s=0.002'])\n"
            "    print('ok')\n")
    (tmp_path / "two.py").write_text(code)
    r = subprocess.run([sys.executable, str(tmp_path / "two.py")], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stderr[-2000:]
    # and the summary states every run's physical plausibility, as its run.json does
    import json

    from cosim.runs.outcomes import PHYSICS_COLUMNS

    summary = pd.read_parquet(tmp_path / "s0" / "summary.parquet")
    infos = {json.loads(f.read_text())["seed"]: json.loads(f.read_text()) for f in (tmp_path / "s0").rglob("run.json")}
    assert len(summary) == 2 and len(infos) == 2
    for _, row in summary.iterrows():
        ph = infos[row.seed]["physics"]
        for c in PHYSICS_COLUMNS:
            assert (pd.isna(row[c]) and ph[c] is None) or row[c] == ph[c], c
    assert summary.speed_max_mps.notna().all()
    d = pd.read_parquet(tmp_path / "s1" / "summary.parquet").sort_values("beacon.period_s")
    assert d[["beacon.period_s", "receiver.entry_timeout_s"]].values.tolist() == [[0.5, 1.0], [1.0, 1.2]]
    assert (d["medium.latency_s"] == 0.002).all() and (d["time.duration_s"] == 2.0).all()
    assert (d.status == "complete").all()
    meta = json.loads((tmp_path / "s1" / "sweep.json").read_text())
    assert meta["sweep_file"] == "<sweep dict>" and len(meta["cases"]) == 2
    # the grid points' config warnings: once each, before the runs (a duration set for every run is
    # deliberate: no "cannot arrive"), and in every run's row (run.json keeps them all)
    assert ("ConfigWarning: <sweep dict>: at 1 of 2 grid points (beacon.period_s=1.0, receiver.entry_timeout_s=1.2)"
            ": receiver.entry_timeout_s") in r.stderr, r.stderr[-3000:]
    assert "cannot arrive" not in r.stderr
    assert d.warnings.str.contains("cannot arrive before time.duration_s").all()
    assert d.set_index("beacon.period_s").warnings.str.contains("entry_timeout_s").tolist() == [False, True]


def test_a_seed_set_for_every_run_is_not_a_second_seed_column(tmp_path):
    from cosim.runs.sweep_file import sweep_columns

    f = write_sweep(tmp_path, 'seeds = 2\n[set]\n"seed" = 5\n"time.duration_s" = 2.0\n')
    sw, base, bp = load_sweep(f)
    tasks = expand(sw, base, bp, tmp_path / "out")
    assert list(sweep_columns(sw)) == ["time.duration_s"]
    assert all(dict(t.fixed) == {"time.duration_s": 2.0} for t in tasks) and len({t.seed for t in tasks}) == 2
