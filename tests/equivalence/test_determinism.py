"""Same config and seed -> identical files; no global random state is read or changed."""

import pathlib
import random

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from cosim.config import load_config
from cosim.runs.runner import run_experiment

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


@pytest.mark.slow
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
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "a/packets.parquet"), pd.read_parquet(tmp_path / "b/packets.parquet")
    )


@pytest.mark.slow
def test_the_digest_tool_runs_the_models_of_its_own_checkout(tmp_path):
    """tools/fixed_seed_digest.py in a second checkout (a worktree of the commit before a change)
    must import cosim.models and cosim.analysis from there, not from the folder cosim was
    installed from (an editable install maps them there); a changed model in the copy shows."""
    import shutil
    import subprocess
    import sys

    root = FIG6C.parents[2]
    other = tmp_path / "other"
    for d in ("cosim", "models", "analysis", "tools", "experiments"):
        shutil.copytree(root / d, other / d, ignore=shutil.ignore_patterns("__pycache__"))
    (other / "models" / "channel.py").write_text(
        (other / "models" / "channel.py").read_text() + "\nMARK_OF_THE_COPY = True\n"
    )
    code = (
        "import sys; sys.argv = ['fixed_seed_digest.py']; sys.path.insert(0, 'tools');"
        "import fixed_seed_digest as f; import cosim.models.channel as c, cosim.analysis.load as a;"
        "f._check_checkout(); print(c.__file__, a.__file__, getattr(c, 'MARK_OF_THE_COPY', False))"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=other, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    chan, load, mark = r.stdout.split()
    assert chan == str(other / "models" / "channel.py") and load == str(other / "analysis" / "load.py")
    assert mark == "True"
