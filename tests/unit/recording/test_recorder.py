"""Run folder files: schemas with units, metadata, row groups, run.json, docs in sync."""

import json
import pathlib

import pyarrow.parquet as pq
import pytest

from cosim.config import parse_config
from cosim.recording import schema
from cosim.recording.run_folder import RunFolder
from cosim.runs.runner import run_experiment
from tests.conftest import tiny_config

DOCS = pathlib.Path(__file__).resolve().parents[3] / "docs"


def test_files_carry_schema_units_and_config(tmp_path):
    cfg = parse_config(tiny_config(seed=11))
    run_experiment(cfg, tmp_path)
    assert not (tmp_path / "packets.parquet").exists()  # lockstep sends no packets
    for name in ("agents", "events", "metrics"):
        sch = schema.SCHEMAS[name]
        f = pq.ParquetFile(tmp_path / f"{name}.parquet")
        s = f.schema_arrow
        assert s.names == sch.names
        assert [x.type for x in s] == [x.type for x in sch]
        for fld in s:
            assert b"unit" in fld.metadata
        meta = s.metadata
        assert json.loads(meta[b"cosim.config"]) == json.loads(json.dumps(cfg.model_dump(mode="json"), sort_keys=True))
        assert meta[b"cosim.seed"] == b"11"
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "complete" and info["seed"] == 11 and info["engine"] == "lockstep"
    assert info["rows"] == {"agents": 33, "events": 0, "metrics": 11}
    assert info["config"]["time"]["duration_s"] == 10.0


def test_rows_are_written_in_row_groups(tmp_path):
    cfg = parse_config(tiny_config(time={"duration_s": 100.0}, output={"row_group_rows": 30}))
    run_experiment(cfg, tmp_path)
    f = pq.ParquetFile(tmp_path / "agents.parquet")
    assert f.metadata.num_rows == 303
    assert f.metadata.num_row_groups >= 10


def test_failed_run_leaves_readable_files_marked_failed(tmp_path, monkeypatch):
    import cosim.engines.lockstep as ls

    calls = {"n": 0}
    real = ls.oracle_views

    def boom(*a, **k):
        calls["n"] += 1
        if calls["n"] > 5:
            raise RuntimeError("injected failure")
        return real(*a, **k)

    monkeypatch.setattr(ls, "oracle_views", boom)
    cfg = parse_config(tiny_config(lockstep={"update": "synchronous"}))
    with pytest.raises(RuntimeError):
        run_experiment(cfg, tmp_path)
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "failed" and "injected failure" in info["error"]
    t = pq.read_table(tmp_path / "agents.parquet")
    assert t.num_rows == 3 * 6  # t = 0 and the 5 steps before the sixth (failing) call


def test_interrupted_run_is_marked(tmp_path, monkeypatch):
    import cosim.engines.lockstep as ls

    def stop(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(ls, "oracle_views", stop)
    cfg = parse_config(tiny_config())
    with pytest.raises(KeyboardInterrupt):
        run_experiment(cfg, tmp_path)
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "interrupted"
    assert pq.read_table(tmp_path / "metrics.parquet").num_rows == 1


def test_row_groups_hold_exactly_row_group_rows_whatever_the_appends(tmp_path):
    """A file's layout depends on its rows only: the same rows appended in other batch sizes (as the
    radio's windows of beacons bring them) give the same file, byte for byte."""
    import numpy as np

    from cosim.recording.schema import PACKETS
    from cosim.recording.writer import TableWriter

    rng = np.random.default_rng(0)
    n = 1000
    kinds = np.where(rng.random(n) < 0.5, "beacon", "jam")
    causes = np.where(rng.random(n) < 0.3, "lost", "received")
    cols = dict(t_tx_s=rng.random(n), t_rx_s=rng.random(n), src=rng.integers(0, 9, n).astype(np.int32),
                dst=rng.integers(0, 9, n).astype(np.int32), kind=kinds, seq=np.arange(n), distance_m=rng.random(n),
                p_receive=rng.random(n), jammed=rng.random(n) < 0.5, inside=rng.random(n) < 0.1,
                delivered=rng.random(n) < 0.5, admitted=rng.random(n) < 0.5, delay_s=rng.random(n),
                quality_measured=np.where(rng.random(n) < 0.2, np.nan, rng.random(n)), t_gen_s=rng.random(n),
                cause=causes, sinr_db=np.full(n, np.nan), interferer_agent=np.full(n, np.nan),
                interferer_jammer=np.full(n, np.nan), bytes_on_air=np.full(n, 30, np.int32))
    files = []
    for k, sizes in enumerate(([1000], [7] * 142 + [6], [333, 1, 555, 111], [64] * 15 + [40])):
        w = TableWriter(tmp_path / f"p{k}.parquet", PACKETS, {}, 128)
        a = 0
        for m in sizes:
            w.append(**{c: v[a: a + m] for c, v in cols.items()})
            a += m
        w.close()
        f = pq.ParquetFile(tmp_path / f"p{k}.parquet")
        assert [f.metadata.row_group(i).num_rows for i in range(f.metadata.num_row_groups)] == [128] * 7 + [104]
        files.append((tmp_path / f"p{k}.parquet").read_bytes())
    assert all(b == files[0] for b in files[1:])


def _event_rows(n, seed=1):
    """n event rows as the recorder makes them: nulls, NaN, every kind, numpy and Python numbers."""
    import numpy as np

    from cosim.recording.schema import EVENT_KINDS

    rng = np.random.default_rng(seed)
    rows = []
    for k in range(n):
        kind = EVENT_KINDS[int(rng.integers(len(EVENT_KINDS)))]
        jam = (float(rng.random()), float(rng.random())) if kind.startswith("jam") else (None, None)
        rows.append((float(k) / 7, int(rng.integers(-1, 50)), kind, float(rng.random()), np.float64(rng.random()),
                     *jam, int(rng.integers(50)) if kind == "jam_learned" else None,
                     np.int64(rng.integers(9)) if kind in ("jam_sent", "jam_learned") else None,
                     float("nan") if k % 97 == 0 else (float(rng.random()) if kind == "jam_learned" else None),
                     int(rng.integers(3)) if kind == "waypoint_reached" else None, float(rng.random()) * 100))
    return rows


def test_event_rows_one_at_a_time_in_batches_and_as_columns_give_the_same_file(tmp_path):
    """Events written a row at a time, in lists of rows (a beacon's learned points) of any sizes,
    or as columns give the same row groups and rows; a row that Arrow will not take as it is
    (a bool for an int) goes through the columns' conversion, as a column of it would."""
    import numpy as np
    import pyarrow as pa

    from cosim.recording.schema import EVENTS
    from cosim.recording.writer import TableWriter

    rows = _event_rows(1000)
    rows[500] = (rows[500][0], True, *rows[500][2:])  # agent True: numpy reads it as 1
    expect = [*rows[:500], (rows[500][0], 1, *rows[500][2:]), *rows[501:]]
    files = []
    for k, sizes in enumerate(([1] * 1000, [1000], [7] * 142 + [6], [333, 1, 555, 111], [128] * 7 + [104])):
        w = TableWriter(tmp_path / f"e{k}.parquet", EVENTS, {}, 128)
        a = 0
        for m in sizes:
            if m == 1 and k == 0:
                w.append_row(*rows[a])
            else:
                w.append_rows(rows[a: a + m])
            a += m
        w.close()
        files.append(tmp_path / f"e{k}.parquet")
    w = TableWriter(tmp_path / "cols.parquet", EVENTS, {}, 128)
    cols = list(zip(*expect))
    w.append(**{f.name: np.array(c, dtype=object) if f.nullable else np.asarray(c) for f, c in zip(EVENTS, cols)})
    w.close()
    ref = pq.read_table(tmp_path / "cols.parquet")
    assert ref.num_rows == 1000 and ref.column("jam_x_m").null_count > 0 and ref.column("latency_s").null_count > 0
    groups = [128] * 7 + [104]
    for f in files:
        pf = pq.ParquetFile(f)
        assert [pf.metadata.row_group(i).num_rows for i in range(pf.metadata.num_row_groups)] == groups
        t = pq.read_table(f)
        for c in ref.column_names:  # (Arrow's equals calls NaN unequal to itself)
            assert t.column(c).null_count == ref.column(c).null_count, (f.name, c)
            assert t.column(c).to_pandas().equals(ref.column(c).to_pandas()), (f.name, c)
        assert pa.compute.sum(pa.compute.is_nan(t.column("latency_s"))).as_py() == 11  # NaN is not null
        assert f.read_bytes() == files[0].read_bytes()
    assert t.column("agent")[500].as_py() == 1
    assert [tuple(r.values()) for r in t.slice(1, 3).to_pylist()] == [
        tuple(None if v is None else (float(v) if isinstance(v, np.floating) else v) for v in r) for r in expect[1:4]]


def test_writer_rejects_wrong_columns(tmp_path):
    folder = RunFolder(tmp_path, {}, 0, "lockstep", ("events",), 10)
    with pytest.raises(ValueError, match="bad columns"):
        folder.tables["events"].append(t_s=[0.0])
    folder.finish("complete", 0.0)


def test_schema_doc_is_current():
    assert (DOCS / "schema.md").read_text() == schema.markdown()


def test_half_finished_append_is_dropped_and_counted_right(tmp_path):
    """Regression: a signal between the column appends and the row count made run.json disagree with the file."""
    from cosim.recording.schema import PACKETS
    from cosim.recording.writer import TableWriter

    w = TableWriter(tmp_path / "p.parquet", PACKETS, {}, 1000)
    row = dict(t_tx_s=[0.0], t_rx_s=[0.1], src=[0], dst=[1], kind=["beacon"], seq=[0], distance_m=[10.0],
               p_receive=[0.9], jammed=[False], inside=[False], delivered=[True], admitted=[True], delay_s=[0.1],
               quality_measured=[0.95], t_gen_s=[0.0], cause=["received"], sinr_db=[float("nan")],
               interferer_agent=[float("nan")], interferer_jammer=[float("nan")], bytes_on_air=[30])
    w.append(**row)
    # an interrupted second append: some columns got their batch, the count did not move
    for name in list(row)[:5]:
        w._cols[name].append(row[name])
    w.close()
    t = pq.read_table(tmp_path / "p.parquet")
    assert t.num_rows == w.rows == 1


def test_signal_inside_a_sample_waits_for_both_tables():
    from cosim.cli.common import raise_interrupt as _raise_interrupt
    from cosim.recording.signals import CRITICAL, critical

    done = []
    with pytest.raises(KeyboardInterrupt):
        with critical():
            _raise_interrupt(15, None)  # held back
            done.append("agents")
            done.append("metrics")
    assert done == ["agents", "metrics"] and not CRITICAL.pending and CRITICAL.depth == 0
    with pytest.raises(KeyboardInterrupt):
        _raise_interrupt(15, None)  # outside a section: at once
