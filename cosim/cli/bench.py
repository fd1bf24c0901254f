"""``cosim bench``: the benchmark workloads, measured in subprocesses (docs/performance.md)."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import click

from cosim.cli.common import UsageProblem
from cosim.config import ConfigError
from cosim.recording.folders import path_too_long


def _int_list(text: str) -> list[int]:
    try:
        vals = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise UsageProblem(
            f"--agents {text!r}: expected comma-separated agent counts, e.g. --agents 7,50,200"
        ) from None
    if not vals or any(v < 2 for v in vals):
        raise UsageProblem(f"--agents {text!r}: every count must be at least 2")
    return vals


@click.command()
@click.option(
    "--workload",
    default="comm-unit-disk,swarm",
    show_default=True,
    metavar="W[,W...]",
    help="comm-unit-disk, swarm, comm-sinr, or all.",
)
@click.option("--agents", "agents", default="7,50,200,1000", show_default=True, metavar="N[,N...]")
@click.option(
    "--duration-s", type=click.FloatRange(min=0.1), default=60.0, show_default=True, help="Simulated seconds."
)
@click.option(
    "--repeat",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    help="Runs per point; the table shows the median.",
)
@click.option("--json", "as_json", is_flag=True, help="One JSON line per run instead of the table.")
@click.option(
    "--out", "out", default=None, help="Parquet file of the results (default runs/bench/bench-<stamp>.parquet)."
)
@click.option(
    "--segments",
    "segment_s",
    type=click.IntRange(min=1),
    default=None,
    metavar="S",
    help="Also cut each run every S simulated seconds: wall, packets, us per delivery, known jam points.",
)
@click.option(
    "--set",
    "overrides",
    multiple=True,
    metavar="KEY=VALUE",
    help="Override a key of every workload's config (dotted), repeatable: e.g. vehicle.model=point.",
)
@click.option(
    "--compare-ns3",
    "compare_ns3",
    is_flag=True,
    help="comm-sinr only: cosim and ns-3's lr-wpan alternately on the same static layouts (the crosscheck extra).",
)
def bench(workload, agents, duration_s, repeat, as_json, out, segment_s, overrides, compare_ns3):
    """Measure the des engine: wall time, deliveries, cost per delivery, peak memory."""
    import pandas as pd

    from cosim.runs.bench import WORKLOADS, run_bench, workload_config
    from cosim.runs.capacity import check_fits

    ns = _int_list(agents)
    sets = tuple(overrides)
    if compare_ns3:
        given = [name for name, value in (("--set", sets), ("--out", out), ("--segments", segment_s)) if value]
        if given:  # (else they would be ignored)
            raise UsageProblem(f"{', '.join(given)}: not with --compare-ns3 (it prints its table, or JSON lines "
                               "with --json; ns-3's side is fixed: the static comm-sinr layout)")
        _compare_ns3(workload, ns, duration_s, repeat, as_json)
        return
    wls = WORKLOADS if workload == "all" else tuple(w.strip() for w in workload.split(","))
    bad = [w for w in wls if w not in WORKLOADS]
    if bad or not wls:
        raise UsageProblem(f"--workload {workload!r}: choose from {', '.join(WORKLOADS)} or all (comma-separated)")
    for w in wls:
        for n in ns:
            try:
                cfg = workload_config(w, n, duration_s, sets=sets)
                check_fits(cfg, f"--workload {w} --agents {n}")
            except ConfigError as exc:
                raise UsageProblem(str(exc).replace("swarm.positions_m: ", "")) from None
    out_path = Path(out) if out else Path("runs") / "bench" / f"bench-{time.strftime('%Y%m%d-%H%M%S')}.parquet"
    _check_writable(out_path)  # before the benchmark: its results must have somewhere to go
    rows = []
    for row in run_bench(wls, ns, duration_s, repeat, segment_s=segment_s, sets=sets):
        rows.append(row)
        if as_json:
            click.echo(json.dumps(row))
        else:
            click.echo(f"  {row['workload']:<15} N={row['agents']:<5} rep {row['repeat']}: {row['wall_s']:.2f} s "
                       f"wall for {row['sim_s']:g} s simulated, {row['deliveries']} deliveries, "
                       f"{row['us_per_delivery']} us each, {row['us_per_reception']} us per evaluated reception, "
                       f"peak {row['peak_rss_mb']} MB", err=True)
    df = pd.DataFrame(rows)
    if not as_json:
        _print_medians(df, rows, repeat, segment_s)
    tmp = out_path.with_name(out_path.name + ".tmp")
    try:
        out_path.parent.mkdir(parents=True, exist_ok=True)
        df.to_parquet(tmp, index=False)
        os.replace(tmp, out_path)
    except OSError as exc:  # the place filled up meanwhile: the rows are on stdout, not lost
        tmp.unlink(missing_ok=True)
        if not as_json:
            for row in rows:
                click.echo(json.dumps(row))
        raise UsageProblem(f"--out {out_path}: cannot write the results ({exc.strerror or exc}); they are printed "
                           "above as JSON lines") from None
    if not as_json:
        click.echo(f"results: {out_path}")


def _check_writable(out_path: Path) -> None:
    """Refuse an --out that cannot be written, in one line, before anything is measured."""
    if out_path.is_dir():
        raise UsageProblem(f"--out {out_path}: is a directory; give the Parquet file to write")
    too_long = path_too_long(out_path)
    if too_long:
        raise UsageProblem(f"--out {str(out_path)[:60]}...: {too_long}")
    probe = out_path.with_name(out_path.name + ".tmp")
    try:
        out_path.parent.mkdir(parents=True, exist_ok=True)
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise UsageProblem(f"--out {out_path}: cannot write there ({exc.strerror or exc})") from None


_MEDIAN_COLUMNS = ["wall_s", "sim_s", "transmissions", "deliveries", "us_per_delivery", "us_per_reception",
                   "beacon_groups", "beacons_alone", "beacon_reads", "control_ticks", "realtime_factor",
                   "peak_rss_mb"]


def _print_medians(df, rows: list[dict], repeat: int, segment_s) -> None:
    """The table of medians per point, and each run's segments when asked for."""
    import pandas as pd

    for c in ("beacon_groups", "beacons_alone", "beacon_reads"):  # none on the shared channel
        df[c] = pd.to_numeric(df[c])
    med = df.groupby(["workload", "agents"], sort=False)[_MEDIAN_COLUMNS].median().reset_index()
    click.echo(f"median of {repeat} run(s) per point:")
    click.echo(med.to_string(index=False))
    for row in rows if segment_s else ():
        click.echo(f"{row['workload']} N={row['agents']} rep {row['repeat']}, every {segment_s} s simulated "
                   f"(the first piece is the set-up):\n{pd.DataFrame(row['segments']).to_string(index=False)}")


#: comm-sinr made static and matched to ns-3's side (cosim.runs.ns3_side): the controller with no
#: gain and no destination speed holds every node where the workload puts it; Poisson beacons at
#: the workload's rate; no processing jitter; ns-3's energy-detection threshold (its sensitivity +
#: 10 dB) as the CCA threshold
STATIC_SINR = ('mobility.model="controller"', "controller.gradient.gain=0.0",
               "controller.movement.destination_speed_mps=0.0", 'beacon.timing="poisson"', 'medium.jitter="none"',
               "medium.csma.cca_threshold_dbm=-90.59")

#: the command that measures ns-3's side of one point (N, duration, seed follow)
NS3_SIDE = ("-m", "cosim.runs.ns3_side")


def _compare_ns3(workload: str, ns: list[int], duration_s: float, repeat: int, as_json: bool) -> None:
    """cosim's comm-sinr (static) and ns-3, alternately per point and repetition; the table of
    microseconds per delivered packet and their ratio (ns-3's over cosim's: above 1, cosim is
    faster)."""
    import statistics
    import subprocess
    import sys

    from cosim.runs.bench import run_bench
    from cosim.runs.ns3_side import ns3_available

    if workload != "comm-sinr":
        raise UsageProblem(f"--compare-ns3: with --workload comm-sinr only, not {workload!r}")
    if not ns3_available():
        raise UsageProblem("--compare-ns3: ns-3 is not installed (pip install -e '.[crosscheck]')")
    table = []
    for n in ns:
        pairs = []
        for rep in range(repeat):
            c = next(run_bench(["comm-sinr"], [n], duration_s, 1, seed=rep, sets=STATIC_SINR))
            r = subprocess.run([sys.executable, *NS3_SIDE, str(n), repr(float(duration_s)), str(rep)],
                               capture_output=True, text=True)
            if r.returncode != 0 or not r.stdout.strip():
                raise RuntimeError(f"ns-3 side N={n}: {(r.stderr.strip().splitlines() or [r.returncode])[-1]}")
            s3 = json.loads(r.stdout.strip().splitlines()[-1])
            pairs.append((c, s3))
            if as_json:
                click.echo(json.dumps({"agents": n, "repeat": rep, "cosim": c, "ns3": s3}))
            else:
                click.echo(f"  N={n:<5} rep {rep}: cosim {c['wall_s']:.2f} s, {c['deliveries']} deliveries, "
                           f"{c['us_per_delivery']} us each; ns-3 {s3['wall_s']:.2f} s, {s3['deliveries']} "
                           f"deliveries, {s3['us_per_delivery']} us each", err=True)
        us_c = statistics.median(c["us_per_delivery"] for c, _ in pairs)
        us_3 = statistics.median(s3["us_per_delivery"] for _, s3 in pairs)
        ratio = statistics.median(s3["us_per_delivery"] / c["us_per_delivery"] for c, s3 in pairs)
        table.append((n, us_c, us_3, ratio))
    if not as_json:
        click.echo(f"median of {repeat} run(s) per point, us per delivered packet (ratio = ns-3 / cosim):")
        click.echo(f"{'N':>6} {'cosim':>10} {'ns-3':>10} {'ratio':>7}")
        for n, a, b, q in table:
            click.echo(f"{n:>6} {a:>10.3f} {b:>10.3f} {q:>7.2f}")
