"""``cosim run``: one experiment into its run folder, its figures and its summary on stdout."""

from __future__ import annotations

import json
import signal
import sys
from pathlib import Path

import click

from cosim.cli.common import EXIT_USAGE, STOPPING, drop_if_empty, fail, load, raise_interrupt, warn
from cosim.config import ConfigError
from cosim.recording.signals import CRITICAL, STOP_SIGNALS, on_interrupt


def _comm_range(info: dict) -> float:
    from cosim.analysis.metrics import channel_params
    from cosim.models.channel import communication_range

    return communication_range(channel_params(info["config"]))


def _fmt(x, spec: str) -> str:
    return "n/a" if x is None or x != x else format(x, spec)


@click.command()
@click.argument("config", type=click.Path(dir_okay=True, path_type=str))
@click.option("--out", "out", type=str, default=None, help="Run folder to write (default runs/<name>/<stamp>-seed<N>).")
@click.option("--seed", type=click.IntRange(min=0), default=None, help="Seed of the run (overrides the config's).")
@click.option(
    "--set", "overrides", multiple=True, metavar="KEY=VALUE", help="Override a config key (dotted), repeatable."
)
@click.option("--engine", type=click.Choice(["lockstep", "des"]), default=None, help="Engine (overrides the config's).")
@click.option("--overwrite", is_flag=True, help="Replace a run already in --out.")
@click.option("--plot/--no-plot", default=True, show_default=True, help="Write figures into RUN/figures/.")
@click.option("--quiet", is_flag=True, help="Print only the run folder's path.")
@click.option("--allow-module", "allow_modules", multiple=True, metavar="NAME",
              help="Run a plug-in from module NAME although it is neither next to the config, in the current "
              "folder, nor an installed cosim.behaviours entry point (its code runs), repeatable.")
@click.option(
    "--baseline/--no-baseline",
    default=True,
    show_default=True,
    help="For a des run, also run the same config on lockstep and report the difference.",
)
def run(config, out, seed, overrides, engine, overwrite, plot, quiet, baseline, allow_modules):
    """Run the experiment CONFIG (a TOML file) and print its run folder."""
    from cosim.plugins import trusted

    with trusted([Path(config).resolve().parent], allow_modules):
        _run(config, out, seed, overrides, engine, overwrite, plot, quiet, baseline)


def _run(config, out, seed, overrides, engine, overwrite, plot, quiet, baseline):
    from cosim.runs.capacity import check_fits
    from cosim.runs.folder_rules import prepare_run_folder
    from cosim.runs.runner import check_plugins

    cfg = load(config, overrides, seed, engine)
    warn(config, cfg, overrides)
    check_fits(cfg, config)  # before a folder is made
    check_plugins(cfg)
    path, created = prepare_run_folder(out, cfg, overwrite)
    info = _run_into(cfg, path, created, quiet)
    try:
        _after_the_run(cfg, path, info, plot, baseline)
    except KeyboardInterrupt:  # the run's files are complete: say where they are
        for sig in STOP_SIGNALS:
            signal.signal(sig, signal.SIG_IGN)
        click.echo(str(path))
        fail(f"interrupted after the run completed; its files in {path} are complete"
             + (" (its figures may be missing: cosim plot RUN draws them)" if plot else ""))
        sys.exit(130)
    click.echo(str(path))
    if not quiet:
        for line in format_run_summary(info):
            click.echo(line)


def _after_the_run(cfg, path, info: dict, plot: bool, baseline: bool) -> None:
    """The lockstep baseline (a failure is a warning: the run itself is whole) and the figures."""
    if info["engine"] == "des" and baseline and cfg.mobility.model == "controller":  # (the baseline flies it)
        from cosim.recording.run_folder import update_run_json
        from cosim.runs.runner import lockstep_baseline

        try:
            info["lockstep_baseline"] = lockstep_baseline(cfg)
        except (OSError, MemoryError) as exc:  # its scratch folder, e.g. a full TMPDIR
            click.echo(f"cosim: warning: no lockstep baseline ({type(exc).__name__}: {exc}); the run in {path} "
                       "is complete", err=True)
        else:
            update_run_json(path, lockstep_baseline=info["lockstep_baseline"])
    if plot:
        from cosim.analysis.figures import plot_run

        try:
            plot_run(path)
        except OSError as exc:
            click.echo(str(path))
            fail(f"cannot write the figures into {path / 'figures'}: {exc.strerror or exc}; the run's files are "
                 "complete (cosim plot RUN draws them later)")
            sys.exit(1)


def _run_into(cfg, path, created: bool, quiet: bool) -> dict:
    """The run itself, with the command's signal handling (SIGINT, SIGTERM and SIGHUP end it like Ctrl-C,
    files closed and marked); every way it can end but success is one line and an exit status."""
    from cosim.cli.progress import progress_bar
    from cosim.recording.folders import FolderBusy
    from cosim.runs.runner import run_experiment

    # Explicit handlers: a run started in the background by a shell inherits SIGINT ignored.
    old = on_interrupt(raise_interrupt)
    STOPPING.update(once=True, now=False)
    bar = None if quiet else progress_bar(cfg)
    try:
        return run_experiment(cfg, path, progress=None if bar is None else bar.to)
    except FolderBusy as exc:  # another run took the folder between the check and the start
        fail(f"--out {exc}")
        sys.exit(EXIT_USAGE)
    except KeyboardInterrupt:
        # more signals now would only cut the report short: the files are closed already
        for sig in old:
            signal.signal(sig, signal.SIG_IGN)
        old = {}
        _say_interrupted(path, created)
        sys.exit(130)
    except ConfigError:
        drop_if_empty(path, created)
        raise
    except Exception as exc:
        click.echo(str(path))
        if (path / "run.json").is_file():
            fail(f"run failed: {type(exc).__name__}: {exc} (details in {path / 'run.json'})")
        else:
            drop_if_empty(path, created)
            fail(f"run failed before it started: {type(exc).__name__}: {exc}")
        sys.exit(1)
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
        STOPPING.update(once=False, now=False)
        CRITICAL.requested = False
        if bar is not None:
            bar.close()


def _say_interrupted(path, created: bool) -> None:
    """What an interrupt left, as run.json says it (not as it should say it)."""
    click.echo(str(path))
    try:
        status = json.loads((path / "run.json").read_text()).get("status")
    except (OSError, ValueError):
        status = None
    if status == "interrupted":
        fail(f"run interrupted; partial files in {path} (run.json status 'interrupted')")
    elif status == "complete":
        fail(f"interrupted after the run completed; its files in {path} are complete")
    else:
        gone = "removed" if drop_if_empty(path, created) else "left as it was"
        fail(f"run interrupted before it started; nothing was written ({path} {gone})")


def format_run_summary(info: dict) -> list[str]:
    """The lines ``cosim run`` prints under the run folder, from its run.json content alone."""
    fin = info.get("final", {})
    counts = info.get("event_counts", {})
    t_stop = info.get("stop_rule_first_met_s")
    held = _fmt(t_stop, "g") + " s" if t_stop is not None else "never"
    lines = [
        f"  engine {info['engine']}, seed {info['seed']}, {info['sim_time_s']:g} s simulated in "
        f"{info['wall_time_s']:.2f} s wall",
        f"  stop rule (centroid in destination square) first held at: {held}",
        f"  jam detections: {counts.get('jam_detected', 0)}",
    ]
    lines += [f"  oracle: {o}" for o in info.get("oracles", [])]
    if info["engine"] == "des" and not info.get("oracles"):
        lines.append("  no oracle: every agent knows only what its radio received and measured")
    lines.append(f"  final J_n = {_fmt(fin.get('J_n'), '.4f')}, r_n = {_fmt(fin.get('r_n'), '.3f')} m, "
                 f"links {fin.get('n_links')}, components {fin.get('n_components')}")
    lines += _packet_lines(info)
    lines += _baseline_lines(info, t_stop, counts)
    return lines


def _packet_lines(info: dict) -> list[str]:
    pc = info.get("packet_counts")
    if not pc:
        return []
    ratio = pc["delivered"] / pc["candidates"] if pc["candidates"] else float("nan")
    in_r = pc["delivered_in_range"] / pc["candidates_in_range"] if pc["candidates_in_range"] else float("nan")
    lines = [f"  packets: {pc['transmissions']} sent, delivery ratio {_fmt(ratio, '.4f')} over all candidates, "
             f"{_fmt(in_r, '.4f')} within the {_comm_range(info):.1f} m range; {pc['admitted']} admitted"]
    if "rx_sinr" in pc:
        lines.append(f"  shared channel: {pc['generated']} generated; at receivers lost to the SINR "
                     f"{pc['rx_sinr']}, receiver busy {pc.get('rx_receiver_busy', 0)}, half duplex "
                     f"{pc['rx_half_duplex']}, below sensitivity {pc['rx_below_sensitivity']}; never on air: radio "
                     f"busy or channel access failed {pc['dropped_busy']}, queue full {pc['dropped_queue']}")
    return lines


def _baseline_lines(info: dict, t_stop, counts: dict) -> list[str]:
    b = info.get("lockstep_baseline")
    if not b:
        return []
    tb = b["stop_rule_first_met_s"]
    if t_stop is not None and tb is not None:
        d = t_stop - tb
        when = "at the same time as" if d == 0 else f"{abs(d):g} s {'later' if d > 0 else 'earlier'} than"
        later = f"met {when} lockstep ({tb:g} s)"
    else:
        later = f"lockstep: {_fmt(tb, 'g') if tb is not None else 'never'}"
    dets = counts.get("jam_detected", 0) - b["jam_detections"]
    lines = [f"  vs lockstep ({b['update']} update, same config): stop rule {later}; "
             f"jam detections {dets:+d} ({b['jam_detections']} on lockstep)"]
    if (info.get("config") or {}).get("jammers"):
        lines.append("  (lockstep knows only the jamming areas: the jammers emit on the sinr channel alone)")
    return lines
