"""The commands that read what runs wrote: ``plot``, ``view``, ``compare`` and ``validate`` (a
config, a sweep file or a run folder)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from cosim.cli.common import EXIT_USAGE, UsageProblem, fail, run_folder_arg, say_oracles, times, warn, writing
from cosim.config import ConfigError, config_to_dict, load_config


@click.command()
@click.argument("run_dir", metavar="RUN", type=str)
@click.option("--at", "at", default=None, metavar="T1,T2,...", help="Times (s) of the snapshot panels.")
@click.option("--animate", is_flag=True, help="Also write RUN/figures/run.gif.")
@click.option("--format", "fmt", type=click.Choice(["png", "pdf", "svg"]), default="png", show_default=True,
              help="File format of the figures.")
@click.option("--dpi", type=click.IntRange(min=30, max=1200), default=150, show_default=True,
              help="Resolution of raster figures (png; the gif has its own).")
def plot(run_dir, at, animate, fmt, dpi):
    """Write the figures of RUN (a run folder, or a sweep folder) into RUN/figures/."""
    from cosim.analysis.figures import plot_run
    from cosim.analysis.load import DamagedRun
    from cosim.analysis.sweep import is_sweep, plot_sweep

    at_times = times(at)  # the arguments before the folder is read
    try:
        if is_sweep(run_dir):
            _say_if_stale_sweep(Path(run_dir))
            png, table = plot_sweep(run_dir, fmt=fmt, dpi=dpi)
            click.echo(table.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
            click.echo(str(png))
            return
        path = run_folder_arg(run_dir)
        made = plot_run(path, at=at_times, animate_gif=animate, fmt=fmt, dpi=dpi)
    except DamagedRun as exc:
        raise UsageProblem(str(exc)) from None
    except OSError as exc:
        raise writing(str(Path(run_dir) / "figures"), exc) from None
    for p in made.values():
        click.echo(str(p))


def _say_if_stale_sweep(path: Path) -> None:
    from cosim.recording.folders import sweep_state

    try:
        meta = json.loads((path / "sweep.json").read_text())
    except (OSError, ValueError):
        return  # the plot says what is wrong with it
    state, sentence = sweep_state(path, meta) if isinstance(meta, dict) else ("", "")
    if state in ("stale", "running"):
        click.echo(f"cosim: warning: {path}: {sentence}; the figure shows the runs finished so far", err=True)


@click.command()
@click.argument("run_dir", metavar="RUN", type=str)
@click.option(
    "--out", "out", default=None, metavar="FILE.html", help="Where to write the page (default RUN/figures/view.html)."
)
@click.option(
    "--max-frames",
    type=click.IntRange(min=2),
    default=1000,
    show_default=True,
    help="Samples kept (evenly spaced); true links are also capped at 500,000 rows.",
)
def view(run_dir, out, max_frames):
    """Write RUN's interactive viewer: one self-contained HTML file (no server, works offline)."""
    from cosim.analysis.load import DamagedRun
    from cosim.analysis.sweep import is_sweep
    from cosim.analysis.view import render

    if is_sweep(run_dir):
        first = next(iter(sorted(p.parent for p in Path(run_dir).rglob("run.json"))), None)
        raise UsageProblem(
            f"{run_dir}: is a sweep folder; view one of its runs" + (f", e.g. cosim view {first}" if first else "")
        )
    path = run_folder_arg(run_dir)
    try:
        page, info = render(path, Path(out) if out else None, max_frames=max_frames)
    except DamagedRun as exc:
        raise UsageProblem(str(exc)) from None
    except OSError as exc:
        raise writing(str(out or Path(run_dir) / "figures"), exc) from None
    click.echo(str(page))
    click.echo(
        f"  {info['bytes'] / 1e6:.1f} MB; {info['frames_kept']} of {info['frames_total']} samples, true links "
        f"every {info['link_step']} frame(s); {info['perceived']}"
    )
    if info.get("frames_limited_by_agents"):
        from cosim.analysis.view import MAX_AGENT_FRAMES

        click.echo(f"  (fewer samples kept for {info['n']:,} agents: a page holds at most {MAX_AGENT_FRAMES:,} "
                   "agent positions)")


@click.command()
@click.argument("runs", metavar="RUN_A RUN_B ...", nargs=-1, required=True)
@click.option(
    "--out", "out", default=None, help="Overlay figure of J_n and r_n (default: compare.png next to the first run)."
)
@click.option(
    "--label",
    "labels",
    multiple=True,
    metavar="TEXT",
    help="Label of each run in the table and legend, in order (default: name [engine, seed]).",
)
def compare(runs, out, labels):
    """Tabulate and overlay several runs (e.g. one scenario on lockstep and on des)."""
    from cosim.analysis.compare import compare_runs
    from cosim.analysis.load import DamagedRun

    dirs = [run_folder_arg(r) for r in runs]
    if labels and len(labels) != len(dirs):
        raise UsageProblem(f"--label: given {len(labels)} times for {len(dirs)} runs; give one per run or none")
    try:
        table, fig = compare_runs(dirs, Path(out) if out else None, list(labels) if labels else None)
    except DamagedRun as exc:
        raise UsageProblem(str(exc)) from None
    except OSError as exc:
        raise writing(f"--out {out}", exc) from None
    click.echo(table)
    click.echo(f"overlay: {fig}")


@click.command()
@click.argument("config", type=str)
@click.option(
    "--set", "overrides", multiple=True, metavar="KEY=VALUE", help="Override a config key (dotted), repeatable."
)
def validate(config, overrides):
    """Validate CONFIG and print the resolved config as JSON, or every problem found.

    CONFIG may also be a run folder: its state is checked (run.json, whether its writer is alive,
    each Parquet file's rows against run.json); exit 0 if it is whole, 2 with the problems if not.
    """
    if Path(config).is_dir() and (Path(config) / "sweep.json").is_file():
        _validate_sweep_folder(Path(config), overrides)
        return
    if Path(config).is_dir():
        _validate_run(Path(config), overrides)
        return
    if _is_sweep_file(config):
        _validate_sweep(config, overrides)
        return
    try:
        cfg = load_config(config, list(overrides))
    except ConfigError as exc:
        for line in str(exc).splitlines():
            fail(line)
        sys.exit(EXIT_USAGE)
    warn(config, cfg, overrides)
    from cosim.runs.capacity import check_fits

    try:
        check_fits(cfg, config)
    except ConfigError as exc:  # valid, but `cosim run` will refuse it on this machine
        click.echo(f"cosim: warning: {exc} (cosim run refuses it here)", err=True)
    say_oracles(config, cfg.oracles())
    if ":" in cfg.controller.behaviour:
        click.echo(f"cosim: note: {config}: controller.behaviour names plug-in code ('{cfg.controller.behaviour}'); "
                   "validate does not import it (a run does, from a trusted place only)", err=True)
    own = [p for p in cfg.protocols if not p.startswith("cosim.")]
    if own:
        click.echo(f"cosim: note: {config}: protocols name plug-in code ({', '.join(own)}); validate does not "
                   "import it (a run does, from a trusted place only)", err=True)
    click.echo(json.dumps(config_to_dict(cfg), indent=2))


def _is_sweep_file(path: str) -> bool:
    from cosim.config import read_toml

    try:
        data = read_toml(path)
    except ConfigError:
        return False  # load_config will say what is wrong with it
    return "base" in data and "swarm" not in data


def _validate_sweep(path: str, overrides) -> None:
    """Every run of a sweep file validated, as `cosim sweep` would expand it."""
    from cosim.runs.sweep_file import RangeSpec, iter_tasks, load_sweep, warning_lines

    sw, base, base_path = load_sweep(path)
    # one task at a time (a sweep of a million runs is validated in constant memory)
    n, points, first, warned = 0, 0, None, []
    for t in iter_tasks(sw, base, base_path, Path("runs") / "sweeps" / sw.name, list(overrides)):
        n += 1
        first = first or t.key
        if t.rep == 0:
            points += 1
            if t.warnings:
                warned.append(t)
    grid = {k: (v.values() if isinstance(v, RangeSpec) else v) for k, v in sw.grid.items()}
    sizes = ([f"{len(sw.cases)} cases"] if sw.cases else []) + [str(len(v)) for v in grid.values()]

    for line in warning_lines(warned, points):
        click.echo(f"cosim: warning: {path}: {line}", err=True)
    click.echo(
        f"cosim: sweep {sw.name}: {n} runs ({' x '.join(sizes) or '1'} "
        f"grid points x {sw.seeds} seeds), every config valid",
        err=True,
    )
    click.echo(
        json.dumps(
            {
                "name": sw.name,
                "base": str(base_path),
                "runs": n,
                "seeds": sw.seeds,
                "set": sw.set,
                "overrides": list(overrides),
                "grid": grid,
                "cases": sw.cases,
                "first_run": first,
            },
            indent=2,
            default=str,
        )
    )


def _validate_sweep_folder(path: Path, overrides) -> None:
    """A sweep folder's state (complete, failed, interrupted, running, or stale: sweep.json says
    running and no live sweep holds its lock) and its summary's rows; exit 2 if it cannot be read."""
    from cosim.analysis.load import DamagedRun
    from cosim.analysis.sweep import load_sweep_summary
    from cosim.recording.folders import sweep_state

    if overrides:
        raise UsageProblem(f"{path}: --set applies to a config file, not to a sweep folder")
    try:
        meta, df = load_sweep_summary(path)
    except DamagedRun as exc:
        raise UsageProblem(str(exc)) from None
    state, sentence = sweep_state(path, meta)
    ok = int((df.status == "complete").sum()) if "status" in df else 0
    click.echo(f"{path}: {sentence}; summary: {len(df)} of {meta.get('runs', '?')} runs, {ok} complete")
    if state == "stale":
        sys.exit(EXIT_USAGE)


def _validate_run(path: Path, overrides) -> None:
    from cosim.analysis.load import DamagedRun, check_run, read_run_json
    from cosim.recording.folders import run_state

    if overrides:
        raise UsageProblem(f"{path}: --set applies to a config file, not to a run folder")
    try:
        info = read_run_json(path)
    except DamagedRun as exc:
        raise UsageProblem(str(exc)) from None
    problems = check_run(path, info, deep=True)  # every data page decoded, every value checked
    state, sentence = run_state(path, info)
    if problems:
        for line in problems:
            fail(line)
        sys.exit(EXIT_USAGE)
    if info.get("tables_dropped"):
        click.echo(f"{path}: {sentence}; {info['tables_dropped']}")
        return
    rows = ", ".join(f"{k} {v}" for k, v in (info.get("rows") or {}).items()) or "none yet"
    click.echo(f"{path}: {sentence}; rows: {rows}")
