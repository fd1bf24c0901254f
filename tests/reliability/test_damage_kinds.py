"""Damage that a footer and a row count cannot see: another schema, a config run.json cannot
stand for, values no run writes (NaN positions, agents that do not exist), corrupt data pages.
Every reader of a run (validate, plot, view, compare, export, load_runs) says one line naming the
file, or load_runs skips the run with a warning. Before, plot, view and compare ended in
tracebacks on most of these while validate called the run whole, and read errors were reported
as "cannot write"."""

from __future__ import annotations

import json
import pathlib
import shutil
import warnings

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from cosim.analysis.checks import TABLES
from tests.conftest import cli_in_process as cosim
from tests.reliability.test_damage import FIG6_COSIM, one_line_error


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    """A complete des run of fig6_cosim (20 s): every table, the full packet log."""
    from cosim.config import load_config
    from cosim.runs.runner import run_experiment

    out = tmp_path_factory.mktemp("good") / "run"
    run_experiment(load_config(FIG6_COSIM, ["time.duration_s=20"]), out)
    return out


def _info(d):
    return json.loads((d / "run.json").read_text())


def _set_info(d, **changes):
    info = _info(d)
    info.update(changes)
    (d / "run.json").write_text(json.dumps(info))


def _config(d, fn):
    info = _info(d)
    fn(info["config"])
    (d / "run.json").write_text(json.dumps(info))


def _rewrite(d, table, fn):
    """Rewrite a table through ``fn(pyarrow.Table) -> Table`` (row counts kept unless fn changes them)."""
    f = d / f"{table}.parquet"
    t = fn(pq.read_table(f))
    pq.write_table(t, f)
    _set_info(d, rows={**_info(d)["rows"], table: t.num_rows})


def _column(t, name, values):
    i = t.schema.get_field_index(name)
    return t.set_column(i, name, pa.array(values))


def _corrupt_pages(d, table):
    """Flip bytes in the middle of the file: the footer and row count stay intact."""
    f = d / f"{table}.parquet"
    b = bytearray(f.read_bytes())
    meta = pq.ParquetFile(f).metadata
    end = meta.row_group(0).column(0).total_compressed_size + 4
    for k in range(4, min(end, len(b) - 8)):
        b[k] ^= 0xFF
    f.write_bytes(bytes(b))


DAMAGE = {
    "config missing": (lambda d: _set_info(d, config=None), "run.json"),
    "config invalid": (lambda d: _config(d, lambda c: c["time"].update(duration_s=-5.0)), "run.json"),
    "config not a table": (lambda d: _set_info(d, config="fig6"), "run.json"),
    "config with an unknown key": (lambda d: _config(d, lambda c: c.update(speed=3)), "run.json"),
    "rows not a table": (lambda d: _set_info(d, rows=[1, 2]), "run.json"),
    "status not a state": (lambda d: _set_info(d, status="weird"), "run.json"),
    "agents: a column missing": (lambda d: _rewrite(d, "agents", lambda t: t.drop_columns(["x_m"])),
                                 "agents.parquet"),
    "agents: a column renamed": (lambda d: _rewrite(d, "agents", lambda t: t.rename_columns(
        ["X" if n == "y_m" else n for n in t.column_names])), "agents.parquet"),
    "agents: positions as strings": (lambda d: _rewrite(d, "agents", lambda t: _column(
        t, "x_m", [str(v) for v in t.column("x_m").to_pylist()])), "agents.parquet"),
    "metrics: a column missing": (lambda d: _rewrite(d, "metrics", lambda t: t.drop_columns(["J_n"])),
                                  "metrics.parquet"),
    "events: another schema": (lambda d: _rewrite(d, "events", lambda t: t.drop_columns(["kind"])),
                               "events.parquet"),
    "packets: another schema": (lambda d: _rewrite(d, "packets", lambda t: t.drop_columns(["delivered"])),
                                "packets.parquet"),
    "agents: NaN positions": (lambda d: _rewrite(d, "agents", lambda t: _column(
        t, "x_m", np.where(np.arange(t.num_rows) % 7 == 3, np.nan, t.column("x_m").to_numpy()))),
        "agents.parquet"),
    "agents: infinite positions": (lambda d: _rewrite(d, "agents", lambda t: _column(
        t, "y_m", np.where(np.arange(t.num_rows) == 5, np.inf, t.column("y_m").to_numpy()))), "agents.parquet"),
    "agents: an agent that does not exist": (lambda d: _rewrite(d, "agents", lambda t: _column(
        t, "agent", np.where(np.arange(t.num_rows) == 2, 99, t.column("agent").to_numpy()).astype(
            t.schema.field("agent").type.to_pandas_dtype()))), "agents.parquet"),
    "agents: a sample missing an agent": (lambda d: _rewrite(d, "agents", lambda t: t.slice(1)), "agents.parquet"),
    "agents: NaN times": (lambda d: _rewrite(d, "agents", lambda t: _column(
        t, "t_s", np.where(np.arange(t.num_rows) < 7, np.nan, t.column("t_s").to_numpy()))), "agents.parquet"),
    "metrics: NaN times": (lambda d: _rewrite(d, "metrics", lambda t: _column(
        t, "t_s", np.where(np.arange(t.num_rows) == 0, np.nan, t.column("t_s").to_numpy()))), "metrics.parquet"),
    "packets: a receiver that does not exist": (lambda d: _rewrite(d, "packets", lambda t: _column(
        t, "dst", np.where(np.arange(t.num_rows) == 0, 1000, t.column("dst").to_numpy()).astype(
            t.schema.field("dst").type.to_pandas_dtype()))), "packets.parquet"),
    "agents: corrupt data pages": (lambda d: _corrupt_pages(d, "agents"), "agents.parquet"),
    "packets: corrupt data pages": (lambda d: _corrupt_pages(d, "packets"), "packets.parquet"),
    "metrics: corrupt data pages": (lambda d: _corrupt_pages(d, "metrics"), "metrics.parquet"),
    "agents.parquet is a folder": (lambda d: ((d / "agents.parquet").unlink(), (d / "agents.parquet").mkdir()),
                                   "agents.parquet"),
    "run.json's writer garbage while running": (lambda d: _set_info(d, status="running", writer="x"), "run.json"),
}


@pytest.fixture(scope="module")
def damaged(good, tmp_path_factory):
    root = tmp_path_factory.mktemp("damaged")
    out = {}
    for name, (damage, _) in DAMAGE.items():
        d = root / name.replace(" ", "_").replace(":", "").replace("'", "")
        shutil.copytree(good, d)
        damage(d)
        out[name] = d
    return out


def test_there_are_twenty_four_kinds():
    assert len(DAMAGE) == 24


#: the kinds only reading a table's pages can see (the others are in run.json or a footer)
IN_THE_PAGES = ("NaN", "infinite", "does not exist", "missing an agent", "corrupt data pages")
#: the tables each reader reads (run.json and every footer and schema are checked by all)
READS = {"validate": TABLES, "plot": TABLES, "export": TABLES, "view": ("agents", "events", "metrics", "packets"),
         "compare": ("events", "metrics")}


def _table_of(name):
    return name.split(":")[0] if ":" in name else "agents"


@pytest.mark.parametrize("name", list(DAMAGE))
def test_every_reader_says_one_line_naming_the_file(name, damaged, good, capsys, tmp_path):
    """Damage in run.json or a footer: every reader refuses the run in one line. Damage only the
    pages show: every reader that reads that table refuses; one that does not (compare reads
    events and metrics) does its work without a traceback."""
    d, needle = damaged[name], DAMAGE[name][1]
    for args in (["validate", d], ["plot", d], ["view", d, "--out", tmp_path / "v.html"],
                 ["compare", d, good, "--out", tmp_path / "c.png"],
                 ["export", d, "--format", "csv", "--out", tmp_path / "x"]):
        code, _, err = cosim(capsys, *args)
        if any(k in name for k in IN_THE_PAGES) and _table_of(name) not in READS[args[0]]:
            assert code == 0 and "Traceback" not in err, (args[0], code, err)
            continue
        one_line_error(code, err, needle)
        assert "cannot write" not in err, (args[0], err)


@pytest.mark.parametrize("name", list(DAMAGE))
def test_load_runs_skips_the_damaged_run_with_a_warning(name, damaged, good, tmp_path):
    from cosim.analysis.load import load_runs

    root = tmp_path / "runs"
    root.mkdir()
    shutil.copytree(damaged[name], root / "a")
    shutil.copytree(good, root / "b")
    table = {"metrics": "metrics", "packets": "packets", "events": "events"}.get(name.split(":")[0], "agents")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        df = load_runs(root, table=table)
    assert set(df.run.astype(str)) <= {str(root / "b")} and str(root / "b") not in df.attrs["skipped"]
    if table != "events":  # (this short run detects nothing: its events table is empty)
        assert set(df.run.astype(str)) == {str(root / "b")}
    assert any("skipped 1" in str(x.message) for x in w), [str(x.message) for x in w]
    assert str(root / "a") in df.attrs["skipped"]


def test_the_good_run_passes_every_reader(good, capsys, tmp_path):
    assert cosim(capsys, "validate", good)[0] == 0
    assert cosim(capsys, "view", good, "--out", tmp_path / "v.html")[0] == 0
    assert pathlib.Path(tmp_path / "v.html").is_file()
