"""The ``cosim`` command line: run, validate, plot, compare, view, sweep and bench.

Bad input (config files, arguments) ends with one line on stderr naming the
file, the key and what is allowed, and exit status 2; ``--debug`` shows the
traceback instead. A run that fails exits 1, an interrupted one 130; both
leave their run folder readable and marked in run.json.
"""

from __future__ import annotations

import json
import signal
import sys
import time
from pathlib import Path

import click

from cosim import __version__
from cosim.config import ConfigError, config_to_dict, load_config
from cosim.config.warnings import config_warnings
from cosim.recording.signals import CRITICAL, SignalInterrupt, forget_caught_interrupts, on_interrupt

EXIT_USAGE = 2


class UsageProblem(Exception):
    """Bad input found by cosim itself (not by click)."""


def _fail(msg: str) -> None:
    click.echo(f"cosim: error: {msg}", err=True)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="cosim")
@click.option("--debug", is_flag=True, help="Show tracebacks instead of one-line errors.")
@click.pass_context
def cli(ctx: click.Context, debug: bool) -> None:
    """cosim: network-plus-mobility co-simulation of UAV swarms under jamming."""
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug


def _load(config: str, overrides: tuple[str, ...], seed: int | None, engine: str | None):
    extra = list(overrides)
    if seed is not None:
        extra.append(f"seed={seed}")
    if engine is not None:
        extra.append(f'engine="{engine}"')
    return load_config(config, extra)


def _drop_if_empty(path: Path, created: bool) -> bool:
    """Remove a run folder this command made if nothing was written into it."""
    try:
        if created and path.is_dir() and not any(path.iterdir()):
            path.rmdir()
            return True
    except OSError:
        pass
    return False


def _warn(source: str, cfg) -> None:
    for w in config_warnings(cfg):
        click.echo(f"cosim: warning: {source}: {w}", err=True)


_STOPPING = {"now": False, "once": False}  # once: `cosim run` ignores signals after the first


def _raise_interrupt(signum, frame):  # SIGTERM ends a run like Ctrl-C: files closed, marked interrupted
    if _STOPPING["once"]:
        if _STOPPING["now"]:  # the run is already ending: a second signal must not cut its clean-up short
            return
        _STOPPING["now"] = True
        CRITICAL.requested = True  # raised again at the next sample if the interrupt below is lost

    if CRITICAL.depth:  # the recorder is writing one sample into two tables: let it finish
        CRITICAL.pending = True
        return
    raise SignalInterrupt(signum)


def _comm_range(info: dict) -> float:
    from cosim.analysis.metrics import channel_params
    from cosim.models.channel import communication_range

    return communication_range(channel_params(info["config"]))


def _fmt(x, spec: str) -> str:
    return "n/a" if x is None or x != x else format(x, spec)


@cli.command()
@click.argument("config", type=click.Path(dir_okay=True, path_type=str))
@click.option("--out", "out", type=str, default=None, help="Run folder to write (default runs/<name>/<stamp>-seed<N>).")
@click.option("--seed", type=click.IntRange(min=0), default=None, help="Seed of the run (overrides the config's).")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="Override a config key (dotted), repeatable.")
@click.option("--engine", type=click.Choice(["lockstep", "des"]), default=None, help="Engine (overrides the config's).")
@click.option("--overwrite", is_flag=True, help="Replace a run already in --out.")
@click.option("--plot/--no-plot", default=True, show_default=True, help="Write figures into RUN/figures/.")
@click.option("--quiet", is_flag=True, help="Print only the run folder's path.")
@click.option("--baseline/--no-baseline", default=True, show_default=True,
              help="For a des run, also run the same config on lockstep and report the difference.")
def run(config, out, seed, overrides, engine, overwrite, plot, quiet, baseline):
    """Run the experiment CONFIG (a TOML file) and print its run folder."""
    from cosim.runs.runner import run_experiment

    from cosim.runs.capacity import check_fits

    cfg = _load(config, overrides, seed, engine)
    _warn(config, cfg)
    check_fits(cfg, config)  # before a folder is made
    from cosim.runs.folder_rules import prepare_run_folder

    path, created = prepare_run_folder(out, cfg, overwrite)
    # Explicit handlers: a run started in the background by a shell inherits SIGINT ignored.
    old = on_interrupt(_raise_interrupt)
    _STOPPING.update(once=True, now=False)
    from cosim.recording.folders import FolderBusy

    from cosim.cli.progress import progress_bar

    bar = None if quiet else progress_bar(cfg)
    try:
        info = run_experiment(cfg, path, progress=None if bar is None else bar.to)
    except FolderBusy as exc:  # another run took the folder between the check and the start
        _fail(f"--out {exc}")
        sys.exit(EXIT_USAGE)
    except KeyboardInterrupt:
        # more signals now would only cut the report short: the files are closed already
        for sig in old:
            signal.signal(sig, signal.SIG_IGN)
        old = {}
        click.echo(str(path))
        try:  # say what run.json says, not what it should say
            status = json.loads((path / "run.json").read_text()).get("status")
        except (OSError, ValueError):
            status = None
        if status == "interrupted":
            _fail(f"run interrupted; partial files in {path} (run.json status 'interrupted')")
        elif status == "complete":
            _fail(f"interrupted after the run completed; its files in {path} are complete")
        else:
            gone = _drop_if_empty(path, created)
            _fail(f"run interrupted before it started; nothing was written ({path} {'removed' if gone else 'left as it was'})")
        sys.exit(130)
    except ConfigError:
        _drop_if_empty(path, created)
        raise
    except Exception as exc:
        click.echo(str(path))
        if (path / "run.json").is_file():
            _fail(f"run failed: {type(exc).__name__}: {exc} (details in {path / 'run.json'})")
        else:
            _drop_if_empty(path, created)
            _fail(f"run failed before it started: {type(exc).__name__}: {exc}")
        sys.exit(1)
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
        _STOPPING.update(once=False, now=False)
        CRITICAL.requested = False
        if bar is not None:
            bar.close()
    if info["engine"] == "des" and baseline:
        from cosim.recording.recorder import update_run_json
        from cosim.runs.runner import lockstep_baseline

        info["lockstep_baseline"] = lockstep_baseline(cfg)
        update_run_json(path, lockstep_baseline=info["lockstep_baseline"])
    if plot:
        from cosim.analysis.figures import plot_run

        plot_run(path)
    click.echo(str(path))
    if quiet:
        return
    fin = info.get("final", {})
    counts = info.get("event_counts", {})
    t_stop = info.get("stop_rule_first_met_s")
    click.echo(f"  engine {info['engine']}, seed {info['seed']}, {info['sim_time_s']:g} s simulated in {info['wall_time_s']:.2f} s wall")
    click.echo(f"  stop rule (centroid in destination square) first held at: {_fmt(t_stop, 'g') + ' s' if t_stop is not None else 'never'}")
    click.echo(f"  jam detections: {counts.get('jam_detected', 0)}")
    for o in info.get("oracles", []):
        click.echo(f"  oracle: {o}")
    if info["engine"] == "des" and not info.get("oracles"):
        click.echo("  no oracle: every agent knows only what its radio received and measured")
    click.echo(f"  final J_n = {_fmt(fin.get('J_n'), '.4f')}, r_n = {_fmt(fin.get('r_n'), '.3f')} m, links {fin.get('n_links')}, components {fin.get('n_components')}")
    pc = info.get("packet_counts")
    if pc:
        ratio = pc["delivered"] / pc["candidates"] if pc["candidates"] else float("nan")
        in_r = pc["delivered_in_range"] / pc["candidates_in_range"] if pc["candidates_in_range"] else float("nan")
        click.echo(f"  packets: {pc['transmissions']} sent, delivery ratio {_fmt(ratio, '.4f')} over all candidates, "
                   f"{_fmt(in_r, '.4f')} within the {_comm_range(info):.1f} m range; {pc['admitted']} admitted")
        if "rx_sinr" in pc:
            click.echo(f"  shared channel: {pc['generated']} generated; at receivers lost to the SINR {pc['rx_sinr']}, "
                       f"half duplex {pc['rx_half_duplex']}, below sensitivity {pc['rx_below_sensitivity']}; never on air: "
                       f"radio busy or channel access failed {pc['dropped_busy']}, queue full {pc['dropped_queue']}")
    b = info.get("lockstep_baseline")
    if b:
        tb = b["stop_rule_first_met_s"]
        if t_stop is not None and tb is not None:
            d = t_stop - tb
            when = "at the same time as" if d == 0 else f"{abs(d):g} s {'later' if d > 0 else 'earlier'} than"
            later = f"met {when} lockstep ({tb:g} s)"
        else:
            later = f"lockstep: {_fmt(tb, 'g') if tb is not None else 'never'}"
        click.echo(f"  vs lockstep ({b['update']} update, same config): stop rule {later}; "
                   f"jam detections {counts.get('jam_detected', 0) - b['jam_detections']:+d} ({b['jam_detections']} on lockstep)")
        if (info.get("config") or {}).get("jammers"):
            click.echo("  (lockstep knows only the jamming areas: the jammers emit on the sinr channel alone)")


def _run_dir(path: str) -> Path:
    p = Path(path)
    if not p.exists():
        raise UsageProblem(f"{p}: no such folder")
    if not (p / "run.json").is_file():
        raise UsageProblem(f"{p}: not a run folder (no run.json) nor a sweep folder (no sweep.json)")
    return p


def _writing(what: str, exc: OSError) -> UsageProblem:
    where = exc.filename or what
    return UsageProblem(f"{where}: cannot write ({exc.strerror or exc})")


def _times(text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        vals = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise UsageProblem(f"--at {text!r}: expected comma-separated times in seconds, e.g. --at 0,50,200") from None
    if not vals or any(v != v or v < 0 for v in vals):
        raise UsageProblem(f"--at {text!r}: expected one or more times >= 0 in seconds")
    return vals


@cli.command()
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

    try:
        if is_sweep(run_dir):
            png, table = plot_sweep(run_dir, fmt=fmt, dpi=dpi)
            click.echo(table.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
            click.echo(str(png))
            return
        path = _run_dir(run_dir)
        made = plot_run(path, at=_times(at), animate_gif=animate, fmt=fmt, dpi=dpi)
    except DamagedRun as exc:
        raise UsageProblem(str(exc)) from None
    except OSError as exc:
        raise _writing(str(Path(run_dir) / "figures"), exc) from None
    for p in made.values():
        click.echo(str(p))


@cli.command()
@click.argument("run_dir", metavar="RUN", type=str)
@click.option("--out", "out", default=None, metavar="FILE.html", help="Where to write the page (default RUN/figures/view.html).")
@click.option("--max-frames", type=click.IntRange(min=2), default=1000, show_default=True,
              help="Samples kept (evenly spaced); links are also capped at 2,000,000 rows.")
def view(run_dir, out, max_frames):
    """Write RUN's interactive viewer: one self-contained HTML file (no server, works offline)."""
    from cosim.analysis.load import DamagedRun
    from cosim.analysis.sweep import is_sweep
    from cosim.analysis.view import render

    if is_sweep(run_dir):
        first = next(iter(sorted(p.parent for p in Path(run_dir).rglob("run.json"))), None)
        raise UsageProblem(f"{run_dir}: is a sweep folder; view one of its runs"
                           + (f", e.g. cosim view {first}" if first else ""))
    path = _run_dir(run_dir)
    try:
        page, info = render(path, Path(out) if out else None, max_frames=max_frames)
    except DamagedRun as exc:
        raise UsageProblem(str(exc)) from None
    except OSError as exc:
        raise _writing(str(out or Path(run_dir) / "figures"), exc) from None
    click.echo(str(page))
    click.echo(f"  {info['bytes'] / 1e6:.1f} MB; {info['frames_kept']} of {info['frames_total']} samples, true links "
               f"every {info['link_step']} frame(s); {info['perceived']}")


@cli.command()
@click.argument("runs", metavar="RUN_A RUN_B ...", nargs=-1, required=True)
@click.option("--out", "out", default=None, help="Overlay figure of J_n and r_n (default: compare.png next to the first run).")
@click.option("--label", "labels", multiple=True, metavar="TEXT",
              help="Label of each run in the table and legend, in order (default: name [engine, seed]).")
def compare(runs, out, labels):
    """Tabulate and overlay several runs (e.g. one scenario on lockstep and on des)."""
    from cosim.analysis.compare import compare_runs
    from cosim.analysis.load import DamagedRun

    dirs = [_run_dir(r) for r in runs]
    if labels and len(labels) != len(dirs):
        raise UsageProblem(f"--label: given {len(labels)} times for {len(dirs)} runs; give one per run or none")
    try:
        table, fig = compare_runs(dirs, Path(out) if out else None, list(labels) if labels else None)
    except DamagedRun as exc:
        raise UsageProblem(str(exc)) from None
    except OSError as exc:
        raise _writing(f"--out {out}", exc) from None
    click.echo(table)
    click.echo(f"overlay: {fig}")


@cli.command()
@click.argument("sweep_file", metavar="SWEEP", type=str)
@click.option("--workers", type=click.IntRange(min=1), default=None, help="Local worker processes (default: all cores).")
@click.option("--scheduler", default=None, metavar="tcp://HOST:PORT",
              help="Run on an existing Dask scheduler (default: $DASK_SCHEDULER_ADDRESS, else an embedded local cluster).")
@click.option("--resume", is_flag=True, help="Skip runs already complete; rerun failed or interrupted ones.")
@click.option("--overwrite", is_flag=True, help="Delete a sweep already in --out and start over.")
@click.option("--out", "out", default=None, help="Sweep folder (default runs/sweeps/<name>).")
@click.option("--quiet", is_flag=True, help="No progress bar; print only the sweep folder.")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="Override a config key of every run (after the sweep's [set], before the grid), repeatable.")
def sweep(sweep_file, workers, scheduler, resume, overwrite, out, quiet, overrides):
    """Run every grid point x seed of SWEEP (a TOML sweep file)."""
    from cosim.runs.sweep import load_sweep, run_sweep

    if workers and scheduler:
        raise UsageProblem("--workers and --scheduler exclude each other (a cluster has its own workers)")
    sw, _, _ = load_sweep(sweep_file)
    folder = Path(out) if out else Path("runs") / "sweeps" / sw.name
    old = on_interrupt(_raise_interrupt)
    try:
        df = run_sweep(sweep_file, folder, workers=workers, scheduler=scheduler, resume=resume,
                       overwrite=overwrite, quiet=quiet, overrides=list(overrides))
    except KeyboardInterrupt:
        click.echo(str(folder))
        if (folder / "summary.parquet").is_file():
            _fail(f"sweep interrupted; finished runs are in {folder / 'summary.parquet'} (resume with --resume)")
        else:
            _fail(f"sweep interrupted before it started; nothing was written to {folder}")
        sys.exit(130)
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
    click.echo(str(folder))
    if quiet:
        return
    ok = int((df.status == "complete").sum())
    click.echo(f"  {len(df)} runs: {ok} complete, {len(df) - ok} failed; summary in {folder / 'summary.parquet'}")
    try:
        meta = json.loads((folder / "sweep.json").read_text())
    except (OSError, ValueError):
        meta = {}
    if meta.get("rerun_not_whole"):
        first = next(iter(meta.get("rerun_reasons", {}).values()), "")
        click.echo(f"  rerun {meta['rerun_not_whole']} finished run(s) that were not whole; first: {first}")
    for _, r in df[df.status != "complete"].iterrows():
        click.echo(f"  failed {r['run']}: {r['error']}")


def _int_list(text: str) -> list[int]:
    try:
        vals = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise UsageProblem(f"--agents {text!r}: expected comma-separated agent counts, e.g. --agents 7,50,200") from None
    if not vals or any(v < 2 for v in vals):
        raise UsageProblem(f"--agents {text!r}: every count must be at least 2")
    return vals


@cli.command()
@click.option("--workload", default="comm-unit-disk,swarm", show_default=True, metavar="W[,W...]",
              help="comm-unit-disk, swarm, comm-sinr, or all.")
@click.option("--agents", "agents", default="7,50,200,1000", show_default=True, metavar="N[,N...]")
@click.option("--duration-s", type=click.FloatRange(min=0.1), default=60.0, show_default=True, help="Simulated seconds.")
@click.option("--repeat", type=click.IntRange(min=1), default=1, show_default=True, help="Runs per point; the table shows the median.")
@click.option("--json", "as_json", is_flag=True, help="One JSON line per run instead of the table.")
@click.option("--out", "out", default=None, help="Parquet file of the results (default runs/bench/bench-<stamp>.parquet).")
@click.option("--segments", "segment_s", type=click.IntRange(min=1), default=None, metavar="S",
              help="Also cut each run every S simulated seconds: wall, packets, us per delivery, known jam points.")
def bench(workload, agents, duration_s, repeat, as_json, out, segment_s):
    """Measure the des engine: wall time, deliveries, cost per delivery, peak memory."""
    import pandas as pd

    from cosim.runs.bench import WORKLOADS, run_bench

    from cosim.runs.bench import workload_config
    from cosim.runs.capacity import check_fits

    ns = _int_list(agents)
    wls = WORKLOADS if workload == "all" else tuple(w.strip() for w in workload.split(","))
    bad = [w for w in wls if w not in WORKLOADS]
    if bad or not wls:
        raise UsageProblem(f"--workload {workload!r}: choose from {', '.join(WORKLOADS)} or all (comma-separated)")
    for w in wls:
        for n in ns:
            try:
                check_fits(workload_config(w, n, duration_s), f"--workload {w} --agents {n}")
            except ConfigError as exc:
                raise UsageProblem(str(exc).replace("swarm.positions_m: ", "")) from None
    out_path = Path(out) if out else Path("runs") / "bench" / f"bench-{time.strftime('%Y%m%d-%H%M%S')}.parquet"
    rows = []
    for row in run_bench(wls, ns, duration_s, repeat, segment_s=segment_s):
        rows.append(row)
        if as_json:
            click.echo(json.dumps(row))
        else:
            click.echo(f"  {row['workload']:<15} N={row['agents']:<5} rep {row['repeat']}: {row['wall_s']:.2f} s wall for "
                       f"{row['sim_s']:g} s simulated, {row['deliveries']} deliveries, {row['us_per_delivery']} us each, "
                       f"{row['us_per_reception']} us per evaluated reception, "
                       f"peak {row['peak_rss_mb']} MB", err=True)
    df = pd.DataFrame(rows)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    df.to_parquet(out_path, index=False)
    if not as_json:
        cols = ["wall_s", "sim_s", "transmissions", "deliveries", "us_per_delivery", "us_per_reception",
                "beacon_groups", "beacons_alone", "beacon_reads", "control_ticks", "realtime_factor", "peak_rss_mb"]
        for c in ("beacon_groups", "beacons_alone", "beacon_reads"):  # none on the shared channel
            df[c] = pd.to_numeric(df[c])
        med = df.groupby(["workload", "agents"], sort=False)[cols].median().reset_index()
        click.echo(f"median of {repeat} run(s) per point:")
        click.echo(med.to_string(index=False))
        for row in rows if segment_s else ():
            click.echo(f"{row['workload']} N={row['agents']} rep {row['repeat']}, every {segment_s} s simulated "
                       f"(the first piece is the set-up):\n{pd.DataFrame(row['segments']).to_string(index=False)}")
        click.echo(f"results: {out_path}")


@cli.command()
@click.argument("config", type=str)
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="Override a config key (dotted), repeatable.")
def validate(config, overrides):
    """Validate CONFIG and print the resolved config as JSON, or every problem found.

    CONFIG may also be a run folder: its state is checked (run.json, whether its writer is alive,
    each Parquet file's rows against run.json); exit 0 if it is whole, 2 with the problems if not.
    """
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
            _fail(line)
        sys.exit(EXIT_USAGE)
    _warn(config, cfg)
    from cosim.runs.capacity import check_fits

    try:
        check_fits(cfg, config)
    except ConfigError as exc:  # valid, but `cosim run` will refuse it on this machine
        click.echo(f"cosim: warning: {exc} (cosim run refuses it here)", err=True)
    _say_oracles(config, cfg.oracles())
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
    from cosim.runs.sweep import RangeSpec, expand, load_sweep

    sw, base, base_path = load_sweep(path)
    tasks = expand(sw, base, base_path, Path("runs") / "sweeps" / sw.name, list(overrides))
    grid = {k: (v.values() if isinstance(v, RangeSpec) else v) for k, v in sw.grid.items()}
    from cosim.config import parse_config

    _warn(f"{path} (first run)", parse_config(tasks[0].config, source=tasks[0].key))
    click.echo(f"cosim: sweep {sw.name}: {len(tasks)} runs ({' x '.join(str(len(v)) for v in grid.values()) or '1'} "
               f"grid points x {sw.seeds} seeds), every config valid", err=True)
    click.echo(json.dumps({"name": sw.name, "base": str(base_path), "runs": len(tasks), "seeds": sw.seeds,
                           "set": sw.set, "overrides": list(overrides), "grid": grid,
                           "first_run": tasks[0].key}, indent=2, default=str))


def _validate_run(path: Path, overrides) -> None:
    from cosim.analysis.load import DamagedRun, check_run, read_run_json

    from cosim.recording.folders import run_state

    if overrides:
        raise UsageProblem(f"{path}: --set applies to a config file, not to a run folder")
    try:
        info = read_run_json(path)
    except DamagedRun as exc:
        raise UsageProblem(str(exc)) from None
    problems = check_run(path, info)
    state, sentence = run_state(path, info)
    if problems:
        for line in problems:
            _fail(line)
        sys.exit(EXIT_USAGE)
    if info.get("tables_dropped"):
        click.echo(f"{path}: {sentence}; {info['tables_dropped']}")
        return
    rows = ", ".join(f"{k} {v}" for k, v in (info.get("rows") or {}).items()) or "none yet"
    click.echo(f"{path}: {sentence}; rows: {rows}")


def _say_oracles(source: str, oracles: list[str]) -> None:
    for o in oracles:
        click.echo(f"cosim: oracle: {source}: {o}", err=True)


def _interrupt(signum, frame):
    raise SignalInterrupt(signum)


def main(argv: list[str] | None = None) -> None:
    """Entry point: turn every bad-input error into one line and exit status 2, and a signal
    outside a run or sweep (which handle their own) into one line and 130."""
    args = sys.argv[1:] if argv is None else argv
    debug = "--debug" in args
    old = {s: signal.signal(s, _interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        _main(args, debug)
    except SystemExit as exc:
        if exc.code == 130 and argv is None:
            # the command line is ending on a signal: further ones are ignored until the process
            # is gone (restored handlers would let one kill it during shutdown, exit -2)
            for s in old:
                signal.signal(s, signal.SIG_IGN)
            old = {}
            forget_caught_interrupts()
        raise
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _main(args: list[str], debug: bool) -> None:
    try:
        cli.main(args=args, prog_name="cosim", standalone_mode=False)
    except click.exceptions.Abort as exc:
        # click turns a KeyboardInterrupt inside a command into Abort (after a new line): a
        # signal while the command ran, said as such
        _fail("interrupted" if isinstance(exc.__cause__, KeyboardInterrupt) else "aborted")
        sys.exit(130)
    except KeyboardInterrupt:  # a signal before a command installed its own handling
        _fail("interrupted")
        sys.exit(130)
    except click.exceptions.UsageError as exc:
        if debug:
            raise
        hint = f" (see 'cosim {exc.ctx.command.name} --help')" if exc.ctx is not None and exc.ctx.command is not None and exc.ctx.command.name != "cli" else " (see 'cosim --help')"
        _fail(exc.format_message() + hint)
        sys.exit(EXIT_USAGE)
    except click.exceptions.ClickException as exc:
        if debug:
            raise
        _fail(exc.format_message())
        sys.exit(EXIT_USAGE)
    except (ConfigError, UsageProblem) as exc:
        if debug:
            raise
        lines = str(exc).splitlines()
        _fail(lines[0] + (f" (and {len(lines) - 1} more problem(s); run 'cosim validate' to list them)" if len(lines) > 1 else ""))
        sys.exit(EXIT_USAGE)

