"""The Python API: what the ``cosim`` command does, for notebooks and scripts.

    import cosim
    cfg = cosim.load_config("experiments/paper/fig6_cosim.toml", {"time.duration_s": 60})
    run = cosim.run(cfg, out="runs/try1")          # a Run: .info, .agents, .metrics, ..., .plot()
    faster = cosim.run(cfg.with_values({"beacon.period_s": 0.2}), out="runs/try2")
    again = cosim.load("runs/try1")                # the same Run, read back
    table = cosim.sweep("experiments/sweeps/smoke.toml")

Errors are the CLI's: ``ConfigError`` (bad config, a run folder that cannot be used) with the
one-line message the command prints.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from cosim.config import RunConfig
from cosim.config.loading import load_config
from cosim.runs.folder_rules import RunFolderProblem, prepare_run_folder

__all__ = ["load_config", "run", "load", "sweep", "prepare_run_folder", "RunFolderProblem"]


def run(config: str | Path | Mapping | RunConfig, out: str | Path | None = None, *, seed: int | None = None,
        engine: str | None = None, overrides: Mapping[str, Any] | Sequence[str] | None = None,
        overwrite: bool = False, plot: bool = False, allow_modules: Sequence[str] = (),
        progress: bool | None = None):
    """Run an experiment and return it as a ``Run`` (``cosim.analysis.load.Run``).

    ``config``: a TOML path, a dict or a RunConfig; ``seed``/``engine``/``overrides`` as the CLI's
    ``--seed``/``--engine``/``--set``; ``out`` as ``--out`` (default runs/<name>/<stamp>-seed<N>).
    A plug-in behaviour is imported only from next to the config file, the current folder, an
    installed ``cosim.behaviours`` entry point, or a module named in ``allow_modules`` (its code
    runs). A failed or interrupted run raises, leaving its folder marked as such. ``progress``: a
    bar of simulated time (``tqdm.auto``: a widget in Jupyter) once the run has taken 3 s, in a
    notebook or on a terminal (None, the default); always (True); never (False).
    """
    from cosim.plugins import trusted

    places = [Path(config).resolve().parent] if isinstance(config, (str, Path)) else []
    with trusted(places, allow_modules):
        return _run(config, out, seed, engine, overrides, overwrite, plot, progress)


def _run(config, out, seed, engine, overrides, overwrite, plot, progress=None):
    import warnings

    from cosim.analysis.load import load_run
    from cosim.config.loading import warn_config
    from cosim.errors import ConfigWarning
    from cosim.runs.capacity import check_fits
    from cosim.runs.progress import progress_bar
    from cosim.runs.runner import check_plugins, run_experiment

    with warnings.catch_warnings():  # said once below, of the config that runs
        warnings.simplefilter("ignore", ConfigWarning)
        cfg = load_config(config, overrides)
    if seed is not None or engine is not None:
        cfg = cfg.with_values({k: v for k, v in (("seed", seed), ("engine", engine)) if v is not None})
    from cosim.config.raw import given_keys

    warn_config(cfg, str(config) if isinstance(config, (str, Path)) else "config", stacklevel=4,
                given=given_keys(overrides))
    check_fits(cfg, str(config) if isinstance(config, (str, Path)) else "config")
    check_plugins(cfg)
    path, _ = prepare_run_folder(out, cfg, overwrite)
    bar = progress_bar(cfg.time.duration_s, progress, "sim s", cfg.name)
    try:
        run_experiment(cfg, path, progress=None if bar is None else (lambda t: bar.update(t - bar.n)))
    finally:
        if bar is not None:
            bar.close()
    if plot:
        from cosim.analysis.figures import plot_run

        plot_run(path)
    return load_run(path, tables=())


def load(path: str | Path):
    """A run folder as a ``Run`` (tables read on first use); ``DamagedRun`` names what is wrong
    with a folder that cannot be read."""
    from cosim.analysis.load import load_run

    return load_run(path, tables=())


def sweep(path: str | Path | Mapping[str, Any], out: str | Path | None = None, *, workers: int | None = None,
          scheduler: str | None = None, resume: bool = False, overwrite: bool = False, quiet: bool = True,
          overrides: Sequence[str] | Mapping[str, Any] | None = None, allow_modules: Sequence[str] = (),
          progress: bool | None = None):
    """Run a sweep file (as ``cosim sweep``), or a sweep given as a dict of the same keys (``base``
    relative to the current folder); returns its summary DataFrame. ``allow_modules`` as in
    ``run``. ``progress``: a bar of finished runs (``tqdm.auto``) in a notebook or on a terminal
    (None), always (True) or never (False; ``quiet=False`` also prints the sweep's closing lines)."""
    from cosim.runs.sweep import run_sweep

    return run_sweep(path, out, workers=workers, scheduler=scheduler, resume=resume, overwrite=overwrite,
                     quiet=quiet, overrides=overrides, allow_modules=allow_modules, progress=progress)
