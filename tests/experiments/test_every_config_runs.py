"""Every shipped config validates and runs briefly; a config not covered here fails the test."""

import pathlib

import pandas as pd
import pytest

from cosim.config import load_config
from cosim.runner import run_experiment

ROOT = pathlib.Path(__file__).resolve().parents[2] / "experiments"
CONFIGS = sorted(p for p in ROOT.rglob("*.toml") if "sweeps" not in p.parts)

# Every experiment config under experiments/ (sweep files aside, which have
# their own tests) is picked up by the parametrisation below, so none can be
# shipped without being run.


def test_paper_configs_are_shipped():
    found = {p.relative_to(ROOT).as_posix() for p in CONFIGS}
    assert {"paper/fig2.toml", "paper/fig3.toml", "paper/fig4.toml", "paper/fig6.toml", "paper/fig6_as_written.toml"} <= found


@pytest.mark.parametrize("path", CONFIGS, ids=[p.relative_to(ROOT).as_posix() for p in CONFIGS])
def test_config_runs_briefly(path, tmp_path):
    cfg = load_config(path, ["time.duration_s=30"])
    info = run_experiment(cfg, tmp_path)
    assert info["status"] == "complete"
    assert info["sim_time_s"] == 30.0
    for name in ("agents", "events", "metrics"):
        df = pd.read_parquet(tmp_path / f"{name}.parquet")
        assert list(df.columns)
    assert len(pd.read_parquet(tmp_path / "agents.parquet")) == 31 * cfg.n_agents
