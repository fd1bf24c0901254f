"""``cosim run``: one experiment into its run folder, its figures and its summary on stdout."""

from __future__ import annotations

import json
import signal
import sys

import click

from cosim.cli.common import EXIT_USAGE, STOPPING, drop_if_empty, fail, load, raise_interrupt, warn
from cosim.config import ConfigError
from cosim.recording.signals import CRITICAL, on_interrupt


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

    cfg = load(config, overrides, seed, engine)
    warn(config, cfg)
    check_fits(cfg, config)  # before a folder is made
    from cosim.runs.folder_rules import prepare_run_folder

    path, created = prepare_run_folder(out, cfg, overwrite)
    # Explicit handlers: a run started in the background by a shell inherits SIGINT ignored.
    old = on_interrupt(raise_interrupt)
    STOPPING.update(once=True, now=False)
    from cosim.recording.folders import FolderBusy

    from cosim.cli.progress import progress_bar

    bar = None if quiet else progress_bar(cfg)
    try:
        info = run_experiment(cfg, path, progress=None if bar is None else bar.to)
    except FolderBusy as exc:  # another run took the folder between the check and the start
        fail(f"--out {exc}")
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
            fail(f"run interrupted; partial files in {path} (run.json status 'interrupted')")
        elif status == "complete":
            fail(f"interrupted after the run completed; its files in {path} are complete")
        else:
            gone = drop_if_empty(path, created)
            fail(f"run interrupted before it started; nothing was written ({path} {'removed' if gone else 'left as it was'})")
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
    if info["engine"] == "des" and baseline:
        from cosim.recording.run_folder import update_run_json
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
