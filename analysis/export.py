"""A run's data in the formats other tools read: ``cosim export RUN --format csv|ns2|geojson``.

- ``csv``: every table of the run folder as ``<table>.csv`` (agents, events, metrics, packets, ...),
  one row per Parquet row, the same columns.
- ``ns2``: ``mobility.ns_movements``, an ns-2 movement trace as ns-3's ``Ns2MobilityHelper``
  reads it: ``$node_(i) set X_ / Y_ / Z_`` for the first sample, then, between consecutive
  samples k and k + 1, ``$ns_ at t_k "$node_(i) setdest x y speed"`` with the speed that reaches
  sample k + 1's position at t_{k+1} (a node that does not move gets no line; a change of
  altitude is a ``$ns_ at t "$node_(i) set Z_ z"`` line, as ns-3 reads it). Node i is agent i.
- ``geojson``: ``run.geojson``, a FeatureCollection: one LineString per agent (its samples, with
  ``times_s``) and one Point per detected jam point (with the detecting agent and the time). By
  default the coordinates are cosim's local metric frame (x east, y north, metres: the
  collection's ``cosim_frame`` says so); with ``origin = (lat, lon)`` they are WGS 84 longitude
  and latitude, the plane's origin placed there (an equirectangular projection on a sphere of
  6,371,008.8 m: within 0.1 % over a few kilometres).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .load import TABLES, load_run

__all__ = ["export_run", "FORMATS", "EARTH_RADIUS_M"]

FORMATS = ("csv", "ns2", "geojson")
EARTH_RADIUS_M = 6_371_008.8  # the mean radius (IUGG)


def export_run(run_dir: str | Path, fmt: str, out: str | Path | None = None,
               origin: tuple[float, float] | None = None) -> list[Path]:
    """Write run_dir's data as ``fmt`` into ``out`` (default RUN/export/); returns the files."""
    if fmt not in FORMATS:
        raise ValueError(f"format {fmt!r}: expected one of {', '.join(FORMATS)}")
    if origin is not None and not (-90 <= origin[0] <= 90 and -180 <= origin[1] <= 180):
        raise ValueError(f"origin {origin}: latitude in [-90, 90] and longitude in [-180, 180]")
    run = load_run(run_dir)
    dest = Path(out) if out is not None else Path(run_dir) / "export"
    dest.mkdir(parents=True, exist_ok=True)
    if fmt == "csv":
        made = []
        for name in TABLES:
            if name in run.tables:
                p = dest / f"{name}.csv"
                run.tables[name].to_csv(p, index=False)
                made.append(p)
        return made
    if fmt == "ns2":
        p = dest / "mobility.ns_movements"
        p.write_text(ns2_trace(run.agents))
        return [p]
    p = dest / "run.geojson"
    p.write_text(json.dumps(geojson(run, origin)))
    return [p]


def ns2_trace(agents) -> str:
    """The ns-2 movement trace of agents.parquet's samples (see the module docstring)."""
    lines = []
    has_z = "z_m" in agents and agents.z_m.notna().any()
    for i, a in agents.sort_values(["agent", "t_s"]).groupby("agent", sort=True):
        t = a.t_s.to_numpy(float)
        x, y = a.x_m.to_numpy(float), a.y_m.to_numpy(float)
        z = a.z_m.to_numpy(float) if has_z else np.zeros(len(t))
        lines += [f"$node_({i}) set X_ {x[0]:.6f}", f"$node_({i}) set Y_ {y[0]:.6f}",
                  f"$node_({i}) set Z_ {z[0]:.6f}"]
        for k in range(len(t) - 1):
            dt = t[k + 1] - t[k]
            d = math.hypot(x[k + 1] - x[k], y[k + 1] - y[k])
            if d > 0 and dt > 0:
                lines.append(f'$ns_ at {t[k]:.6f} "$node_({i}) setdest {x[k + 1]:.6f} {y[k + 1]:.6f} {d / dt:.9f}"')
            if z[k + 1] != z[k]:
                lines.append(f'$ns_ at {t[k + 1]:.6f} "$node_({i}) set Z_ {z[k + 1]:.6f}"')
    return "\n".join(lines) + "\n"


def _to_lonlat(x: np.ndarray, y: np.ndarray, origin) -> tuple[np.ndarray, np.ndarray]:
    lat0, lon0 = map(math.radians, origin)
    lat = lat0 + y / EARTH_RADIUS_M
    lon = lon0 + x / (EARTH_RADIUS_M * math.cos(lat0))
    return np.degrees(lon), np.degrees(lat)


def geojson(run, origin=None) -> dict:
    """A FeatureCollection of the trajectories and the detected jam points."""

    def xy(x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        if origin is not None:
            x, y = _to_lonlat(x, y, origin)
        return np.round(np.column_stack([x, y]), 9).tolist()

    feats = []
    for i, a in run.agents.sort_values(["agent", "t_s"]).groupby("agent", sort=True):
        feats.append({"type": "Feature", "properties": {"kind": "trajectory", "agent": int(i),
                                                        "times_s": a.t_s.round(6).tolist()},
                      "geometry": {"type": "LineString", "coordinates": xy(a.x_m, a.y_m)}})
    ev = run.events
    det = ev[ev.kind == "jam_detected"] if len(ev) else ev
    for (px, py), (_, e) in zip(xy(det.jam_x_m, det.jam_y_m) if len(det) else [], det.iterrows()):
        feats.append({"type": "Feature", "properties": {"kind": "jam_point", "agent": int(e.agent),
                                                        "t_s": float(e.t_s)},
                      "geometry": {"type": "Point", "coordinates": [px, py]}})
    frame = ("WGS 84 longitude, latitude; the local plane's origin at latitude {:.7f}, longitude {:.7f}"
             .format(*origin) if origin is not None else "local metric plane: x east, y north, metres "
             "(pass an origin for longitude and latitude)")
    return {"type": "FeatureCollection", "cosim_frame": frame, "features": feats}
