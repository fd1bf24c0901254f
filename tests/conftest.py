"""Shared fixtures: paper runs made once per session, small configs."""

from __future__ import annotations

import os
import pathlib
import sys

import pytest

# The suite starts some two hundred Python processes (the command, sweeps' workers, tools), each
# importing cosim from its source. With PYTHONDONTWRITEBYTECODE set (as many container images
# set it) each of them compiles every module again and pytest rewrites every test module's
# asserts again in each worker: measured, the quick set took 103 s with it and 71 s without
# (2 workers). So the suite keeps bytecode: in its own processes and in those it starts.
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
sys.dont_write_bytecode = False

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAPER = ROOT / "experiments" / "paper"


@pytest.fixture(scope="session")
def paper_run(tmp_path_factory):
    """paper_run(name, *overrides) -> loaded Run of experiments/paper/<name>.toml (cached)."""
    from cosim.analysis.load import load_run
    from cosim.config import load_config
    from cosim.runs.runner import run_experiment

    cache = {}

    def get(name: str, *overrides: str):
        key = (name, overrides)
        if key not in cache:
            cfg = load_config(PAPER / f"{name}.toml", list(overrides))
            out = tmp_path_factory.mktemp(name)
            run_experiment(cfg, out)
            cache[key] = load_run(out)
        return cache[key]

    return get


def tool_module(name: str):
    """The script tools/<name>.py of the repository, imported as a module."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def tiny_config(**sections) -> dict:
    """A small valid config dict (3 agents, 10 steps); sections override keys."""
    cfg = {
        "name": "tiny",
        "engine": "lockstep",
        "time": {"duration_s": 10.0, "control_period_s": 1.0},
        "swarm": {"positions_m": [[0, 0], [30, 0], [15, 25]]},
        "destination": {"position_m": [100, 100]},
    }
    for k, v in sections.items():
        if isinstance(v, dict) and isinstance(cfg.get(k), dict):
            cfg[k] = {**cfg[k], **v}
        else:
            cfg[k] = v
    return cfg


def cosim_in_process(*args, cwd=None):
    """``cosim ARGS`` run by ``cosim.cli.main`` in this process (from ``cwd``): its exit status
    and what it printed, as a subprocess's ``CompletedProcess`` (an exception escaping the
    command: status 1 and its traceback on stderr)."""
    import contextlib
    import io
    import os
    import subprocess
    import traceback

    from cosim.cli.commands import main

    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    os.chdir(cwd or here)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                main([str(a) for a in args])
                code = 0
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            except BaseException:
                traceback.print_exc()
                code = 1
    finally:
        os.chdir(here)
    return subprocess.CompletedProcess(list(args), code, out.getvalue(), err.getvalue())


def cli_in_process(capsys, *args):
    """(exit status, stdout, stderr) of ``cosim ARGS`` run in this process (cosim.cli.main)."""
    r = cosim_in_process(*args)
    return r.returncode, r.stdout, r.stderr
