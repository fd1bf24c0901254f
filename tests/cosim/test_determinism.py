"""Same config and seed -> identical files; no global random state is read or changed."""

import pathlib
import random

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from cosim.config import load_config
from cosim.runner import run_experiment

FIG6C = pathlib.Path(__file__).resolve().parents[2] / "experiments" / "paper" / "fig6_cosim.toml"
SHORT = ["time.duration_s=60"]


def tables(path):
    return {t: pq.read_table(path / f"{t}.parquet") for t in ("agents", "events", "metrics", "packets")}


def test_identical_parquet_contents_for_same_seed(tmp_path):
    cfg = load_config(FIG6C, SHORT)
    run_experiment(cfg, tmp_path / "a")
    run_experiment(cfg, tmp_path / "b")
    ta, tb = tables(tmp_path / "a"), tables(tmp_path / "b")
    for name in ta:
        assert ta[name].schema == tb[name].schema and ta[name].schema.metadata == tb[name].schema.metadata
        # NaN-aware comparison of every value (arrow's equals treats NaN != NaN)
        pd.testing.assert_frame_equal(ta[name].to_pandas(), tb[name].to_pandas(), check_exact=True)


def test_different_seeds_differ(tmp_path):
    run_experiment(load_config(FIG6C, SHORT + ["seed=1"]), tmp_path / "a")
    run_experiment(load_config(FIG6C, SHORT + ["seed=2"]), tmp_path / "b")
    pa_, pb = tables(tmp_path / "a")["packets"], tables(tmp_path / "b")["packets"]
    assert not pa_.equals(pb)


def test_global_random_state_neither_read_nor_changed(tmp_path):
    cfg = load_config(FIG6C, SHORT)
    np.random.seed(123)
    random.seed(123)
    before_np, before_py = np.random.get_state(), random.getstate()
    run_experiment(cfg, tmp_path / "a")
    after_np, after_py = np.random.get_state(), random.getstate()
    assert before_py == after_py
    assert before_np[0] == after_np[0] and (before_np[1] == after_np[1]).all() and before_np[2:] == after_np[2:]
    # a different global state gives the same run: nothing reads it
    np.random.seed(999)
    random.seed(999)
    run_experiment(cfg, tmp_path / "b")
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "a/packets.parquet"), pd.read_parquet(tmp_path / "b/packets.parquet"))
