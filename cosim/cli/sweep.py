"""``cosim sweep``: every grid point x seed of a sweep file, on local cores or a Dask cluster."""

from __future__ import annotations

import json
import signal
import sys
from pathlib import Path

import click

from cosim.cli.common import UsageProblem, fail, raise_interrupt
from cosim.recording.signals import on_interrupt


@click.command()
@click.argument("sweep_file", metavar="SWEEP", type=str)
@click.option(
    "--workers", type=click.IntRange(min=1), default=None, help="Local worker processes (default: all cores)."
)
@click.option(
    "--scheduler",
    default=None,
    metavar="tcp://HOST:PORT",
    help="Run on an existing Dask scheduler (default: $DASK_SCHEDULER_ADDRESS, else an embedded local cluster).",
)
@click.option("--resume", is_flag=True, help="Skip runs already complete; rerun failed or interrupted ones.")
@click.option("--overwrite", is_flag=True, help="Delete a sweep already in --out and start over.")
@click.option("--out", "out", default=None, help="Sweep folder (default runs/sweeps/<name>).")
@click.option("--quiet", is_flag=True, help="No progress bar; print only the sweep folder.")
@click.option(
    "--set",
    "overrides",
    multiple=True,
    metavar="KEY=VALUE",
    help="Override a config key of every run (after the sweep's [set], before the grid), repeatable.",
)
@click.option("--allow-module", "allow_modules", multiple=True, metavar="NAME",
              help="Run a plug-in from module NAME although it is neither next to the sweep's configs, in the "
              "current folder, nor an installed cosim.behaviours entry point (its code runs), repeatable.")
def sweep(sweep_file, workers, scheduler, resume, overwrite, out, quiet, overrides, allow_modules):
    """Run every grid point x seed of SWEEP (a TOML sweep file)."""
    from cosim.runs.sweep import SweepCutShort, run_sweep
    from cosim.runs.sweep_file import load_sweep

    if workers and scheduler:
        raise UsageProblem("--workers and --scheduler exclude each other (a cluster has its own workers)")
    sw, _, _ = load_sweep(sweep_file)
    folder = Path(out) if out else Path("runs") / "sweeps" / sw.name
    old = on_interrupt(raise_interrupt)
    try:
        df = run_sweep(
            sweep_file,
            folder,
            workers=workers,
            scheduler=scheduler,
            resume=resume,
            overwrite=overwrite,
            quiet=quiet,
            overrides=list(overrides),
            allow_modules=allow_modules,
            on_warning=lambda line: click.echo(f"cosim: warning: {line}", err=True),
            progress=False if quiet else None,
        )
    except SweepCutShort as exc:  # a full disk, a scheduler gone: the finished runs are kept
        click.echo(str(folder))
        fail(str(exc))
        sys.exit(1)
    except KeyboardInterrupt:
        click.echo(str(folder))
        if (folder / "summary.parquet").is_file():
            fail(f"sweep interrupted; finished runs are in {folder / 'summary.parquet'} (resume with --resume)")
        else:
            fail(f"sweep interrupted before it started; nothing was written to {folder}")
        sys.exit(130)
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
    click.echo(str(folder))
    if quiet:
        return
    ok = int((df.status == "complete").sum())
    click.echo(f"  {len(df)} runs: {ok} complete, {len(df) - ok} failed; summary in {folder / 'summary.parquet'}")
    click.echo("  " + sweep_outcome(df))
    try:
        meta = json.loads((folder / "sweep.json").read_text())
    except (OSError, ValueError):
        meta = {}
    if meta.get("rerun_not_whole"):
        first = next(iter(meta.get("rerun_reasons", {}).values()), "")
        click.echo(f"  rerun {meta['rerun_not_whole']} finished run(s) that were not whole; first: {first}")
    for _, r in df[df.status != "complete"].iterrows():
        click.echo(f"  failed {r['run']}: {r['error']}")


def sweep_outcome(df) -> str:
    """One line of what the sweep's runs did: how many arrived, the median arrival, detections,
    lost agents and collisions (the summary's columns; a column no run filled is left out)."""
    done = df[df.status == "complete"]
    n = len(done)
    if not n:
        return "outcome: no run completed"
    parts = [f"arrived {int(done.reached.sum())}/{n}"]
    if done.reached.any():
        parts.append(f"median arrival {float(done.stop_rule_s.dropna().median()):.1f} s")
    parts.append(f"detections median {float(done.detections.median()):g}")
    for col, name in (("agents_lost", "agents lost"), ("collisions", "collisions")):
        if col in done and done[col].notna().any():
            parts.append(f"{name} {int(done[col].fillna(0).sum())} in {int((done[col].fillna(0) > 0).sum())} runs")
    return "outcome: " + ", ".join(parts)
