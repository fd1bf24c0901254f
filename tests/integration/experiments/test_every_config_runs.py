"""Every shipped config validates and runs briefly; a config not covered here fails the test."""

import pathlib

import pandas as pd
import pytest

from cosim.config import load_config
from cosim.runs.runner import run_experiment

ROOT = pathlib.Path(__file__).resolve().parents[3] / "experiments"
CONFIGS = sorted(p for p in ROOT.rglob("*.toml") if "sweeps" not in p.parts)

# Every experiment config under experiments/ (sweep files aside, which have
# their own tests) is picked up by the parametrisation below, so none can be
# shipped without being run.


def test_paper_configs_are_shipped():
    found = {p.relative_to(ROOT).as_posix() for p in CONFIGS}
    assert {
        "paper/fig2.toml",
        "paper/fig3.toml",
        "paper/fig4.toml",
        "paper/fig6.toml",
        "paper/fig6_as_written.toml",
    } <= found


STEPS = 12  # control steps each config runs


def _param(p):
    # the 1000-agent scenario and the shared channel's aloha and congestion runs take 1.5-2.5 s
    # even for 12 steps: in the whole suite (CI), not on every edit
    marks = [pytest.mark.slow] if "1000" in p.stem or p.stem in ("aloha", "congestion") else []
    return pytest.param(p, marks=marks, id=p.relative_to(ROOT).as_posix())


@pytest.mark.parametrize("path", [_param(p) for p in CONFIGS])
def test_config_runs_briefly(path, tmp_path):
    h = load_config(path).time.control_period_s
    cfg = load_config(path, [f"time.duration_s={STEPS * h!r}"])
    info = run_experiment(cfg, tmp_path)
    assert info["status"] == "complete"
    assert info["sim_time_s"] == pytest.approx(STEPS * h)
    for name in ("agents", "events", "metrics"):
        df = pd.read_parquet(tmp_path / f"{name}.parquet")
        assert list(df.columns)
    every, steps = cfg.output.sample_every_steps, cfg.time.steps  # samples at 0, every, 2 every, ..., the last step
    samples = len(set(range(0, steps, every)) | {steps})
    assert len(pd.read_parquet(tmp_path / "agents.parquet")) == samples * cfg.n_agents
