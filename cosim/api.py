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

from pathlib import Path
from typing import Any, Mapping, Sequence

from .config import (ConfigError, RunConfig, apply_overrides, config_to_dict, given_keys, parse_config, read_toml,
                     set_dotted)

__all__ = ["load_config", "run", "load", "sweep", "prepare_run_folder", "RunFolderProblem"]


class RunFolderProblem(ConfigError):
    """The run folder asked for cannot take this run (it holds other files, another run, or is
    inside a run or sweep folder); the message says which and what to do."""


def _apply(data: dict, overrides) -> dict:
    """``data`` with overrides given as {"dotted.key": value} or ["dotted.key=value", ...]."""
    if not overrides:
        return data
    if isinstance(overrides, Mapping):
        import copy

        data = copy.deepcopy(data)
        for k, v in overrides.items():
            set_dotted(data, k, copy.deepcopy(v), source="overrides")
        return data
    return apply_overrides(data, list(overrides))


def load_config(source: str | Path | Mapping | RunConfig,
                overrides: Mapping[str, Any] | Sequence[str] | None = None) -> RunConfig:
    """A validated, frozen config from a TOML file, a dict or a config, with overrides given as
    {"dotted.key": value} or ["dotted.key=value", ...] (as ``--set``)."""
    given = given_keys(overrides)
    if isinstance(source, RunConfig):
        return parse_config(_apply(config_to_dict(source), overrides), "<config>", given) if overrides else source
    if isinstance(source, Mapping):
        return parse_config(_apply(dict(source), overrides), "<dict>", given)
    return parse_config(_apply(read_toml(source), overrides), str(source), given)


def _ancestor_with(path: Path, name: str) -> Path | None:
    for parent in path.resolve().parents:
        if (parent / name).is_file():
            return parent
    return None


def prepare_run_folder(out: str | Path | None, cfg: RunConfig, overwrite: bool = False) -> tuple[Path, bool]:
    """The run folder for ``cfg`` (``out``, or runs/<name>/<stamp>-seed<N>), checked and made
    writable; returns (path, whether this call made it).

    A run goes only into a new or empty folder, or one holding a run when ``overwrite`` (which
    removes only cosim's files of that run); never into a folder being written, a sweep folder,
    a folder holding other files, or a folder inside another run or sweep.
    """
    from .folders import clear_run_folder, describe, live_writer
    from .runner import default_run_dir

    path = Path(out) if out is not None else default_run_dir(cfg)
    flag = f"--out {path}"
    if path.exists() and not path.is_dir():
        raise RunFolderProblem(f"{flag}: exists and is not a directory")
    for marker, what in (("run.json", "run"), ("sweep.json", "sweep")):
        outer = _ancestor_with(path, marker)
        if outer is not None:
            raise RunFolderProblem(f"{flag}: is inside the {what} folder {outer}; a run folder cannot be inside "
                                   f"another {what}'s folder, choose another --out")
    existed = path.exists()
    if existed:
        w = live_writer(path)
        if w is not None:
            raise RunFolderProblem(f"{flag}: another cosim run is writing there ({describe(w)})")
        if (path / "sweep.json").exists():
            raise RunFolderProblem(f"{flag}: holds a sweep (sweep.json); a run goes into a new or empty folder")
        if (path / "run.json").exists():
            if not overwrite:
                raise RunFolderProblem(f"{flag}: already holds a run (run.json); pass --overwrite to replace it")
            try:
                clear_run_folder(path)  # only what cosim wrote; the user's own files stay
            except OSError as exc:
                raise RunFolderProblem(f"{flag}: cannot remove the old run ({exc.strerror or exc})") from None
        elif any(path.iterdir()):
            inner = next(iter(sorted(p.parent for p in path.rglob("run.json"))), None)
            why = f"runs are inside it ({inner})" if inner else "it holds other files"
            raise RunFolderProblem(f"{flag}: {why}; a run goes into a new or empty folder, or one holding a run "
                                   "(with --overwrite)")
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".cosim-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise RunFolderProblem(f"{flag}: cannot write there ({exc.strerror or exc})") from None
    return path, not existed


def run(config: str | Path | Mapping | RunConfig, out: str | Path | None = None, *, seed: int | None = None,
        engine: str | None = None, overrides: Mapping[str, Any] | Sequence[str] | None = None,
        overwrite: bool = False, plot: bool = False):
    """Run an experiment and return it as a ``Run`` (``cosim.analysis.load.Run``).

    ``config``: a TOML path, a dict or a RunConfig; ``seed``/``engine``/``overrides`` as the CLI's
    ``--seed``/``--engine``/``--set``; ``out`` as ``--out`` (default runs/<name>/<stamp>-seed<N>).
    A failed or interrupted run raises, leaving its folder marked as such.
    """
    from .analysis.load import load_run
    from .capacity import check_fits
    from .runner import run_experiment

    cfg = load_config(config, overrides)
    if seed is not None or engine is not None:
        cfg = cfg.with_values({k: v for k, v in (("seed", seed), ("engine", engine)) if v is not None})
    check_fits(cfg, str(config) if isinstance(config, (str, Path)) else "config")
    path, _ = prepare_run_folder(out, cfg, overwrite)
    run_experiment(cfg, path)
    if plot:
        from .analysis.figures import plot_run

        plot_run(path)
    return load_run(path, tables=())


def load(path: str | Path):
    """A run folder as a ``Run`` (tables read on first use); ``DamagedRun`` names what is wrong
    with a folder that cannot be read."""
    from .analysis.load import load_run

    return load_run(path, tables=())


def sweep(path: str | Path, out: str | Path | None = None, *, workers: int | None = None,
          scheduler: str | None = None, resume: bool = False, overwrite: bool = False, quiet: bool = True,
          overrides: Sequence[str] | Mapping[str, Any] | None = None):
    """Run a sweep file (as ``cosim sweep``); returns its summary DataFrame."""
    from .sweeps import run_sweep

    return run_sweep(path, out, workers=workers, scheduler=scheduler, resume=resume, overwrite=overwrite,
                     quiet=quiet, overrides=overrides)
