"""``cosim export``: a run's data for other tools (CSV, an ns-2 movement trace, GeoJSON)."""

from __future__ import annotations

from pathlib import Path

import click

from cosim.cli.common import UsageProblem, run_folder_arg, writing


def _origin(ctx, param, value):
    if value is None:
        return None
    try:
        lat, lon = (float(v) for v in value.split(","))
    except ValueError:
        raise click.BadParameter(f"{value!r}: expected LAT,LON in degrees, e.g. 48.1372,11.5756") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise click.BadParameter(f"{value!r}: latitude in [-90, 90], longitude in [-180, 180]")
    return lat, lon


@click.command()
@click.argument("run_dir", metavar="RUN", type=str)
@click.option("--format", "fmt", type=click.Choice(["csv", "ns2", "geojson"]), required=True,
              help="csv: every table; ns2: a movement trace for ns-3's Ns2MobilityHelper; geojson: "
                   "trajectories and jam points.")
@click.option("--out", default=None, metavar="DIR", help="Where to write (default RUN/export/).")
@click.option("--origin", default=None, metavar="LAT,LON", callback=_origin,
              help="geojson: place the local plane's origin here and write longitude, latitude.")
def export(run_dir, fmt, out, origin):
    """Write RUN's data in a format other tools read (docs/export.md)."""
    from cosim.analysis.export import export_run
    from cosim.analysis.load import DamagedRun

    if origin is not None and fmt != "geojson":
        raise UsageProblem("--origin: only with --format geojson")
    path = run_folder_arg(run_dir)
    try:
        made = export_run(path, fmt, Path(out) if out else None, origin)
    except DamagedRun as exc:
        raise UsageProblem(str(exc)) from None
    except OSError as exc:
        raise writing(str(out or Path(run_dir) / "export"), exc) from None
    for p in made:
        click.echo(str(p))
