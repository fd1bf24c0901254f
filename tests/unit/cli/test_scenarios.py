"""cosim list and cosim init, with the installed console script from a folder outside the
checkout: the shipped configs are found through the package, copied, and validate."""

from __future__ import annotations

import shutil
import subprocess

import pytest


def cosim(*args, cwd):
    exe = shutil.which("cosim")
    if exe is None:
        pytest.fail("the cosim console script is not installed: pip install -e '.[test]'")
    return subprocess.run([exe, *args], cwd=cwd, capture_output=True, text=True, timeout=120)


def test_list_shows_every_shipped_config_with_its_description(tmp_path):
    r = cosim("list", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    names = [line.split()[0] for line in lines]
    assert {"paper/fig6_cosim", "radio/fig6_sinr", "scenarios/u_trap", "sweeps/smoke"} <= set(names)
    assert len(names) == len(set(names)) >= 30
    fig6 = next(line for line in lines if line.startswith("paper/fig6_cosim "))
    assert "Paper Fig 6 on the des engine" in fig6


@pytest.mark.slow
def test_init_copies_a_config_and_a_sweep_with_its_base_and_never_replaces(tmp_path):
    r = cosim("init", "fig6_cosim", "mine", cwd=tmp_path)
    assert r.returncode == 0 and (tmp_path / "mine" / "fig6_cosim.toml").is_file(), r.stderr
    r = cosim("init", "sweeps/smoke", "sweep", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "sweep" / "smoke.toml").read_text()
    assert 'base = "fig6_cosim.toml"' in text and (tmp_path / "sweep" / "fig6_cosim.toml").is_file()
    r = cosim("validate", "sweep/smoke.toml", cwd=tmp_path)
    assert r.returncode == 0 and "every config valid" in r.stderr, r.stderr
    (tmp_path / "sweep" / "smoke.toml").write_text(text + "\n# mine now\n")
    r = cosim("init", "sweeps/smoke", "sweep", cwd=tmp_path)
    assert r.returncode == 2 and "exists" in r.stderr and "Traceback" not in r.stderr
    assert (tmp_path / "sweep" / "smoke.toml").read_text().endswith("# mine now\n")
    r = cosim("init", "no_such_thing", "x", cwd=tmp_path)
    assert r.returncode == 2 and "cosim list" in r.stderr and not (tmp_path / "x").exists()
