"""``cosim view``: one self-contained HTML file to scrub through a run in a browser.

The page is our own (a canvas, an SVG-free chart, a slider) with the run's data in one embedded
JSON block: no server, no network, no library to load, so it opens from disk and works offline.
What it shows at the slider's time t:

- agents at their sampled positions with trails of the last ``trail_s`` seconds;
- links coloured by quality phi: the true links (a_ij >= P_T after jamming, computed as the
  recorder does), or, for a chosen agent of a des run with a packet log, the links as that agent
  perceives them: the senders it admitted within ``receiver.entry_timeout_s`` before t, drawn
  where they were when they sent and coloured by the quality its receiver measured;
- jamming areas active at t, jammers where they are at t (sinr channel), jam detections as they
  happen, and for a chosen agent the jam points it knows at t (its own detections and those it
  learned; lockstep: the global list);
- the destination square; J_n, r_n and the delivery ratio over time with a cursor at t;
- hovering an agent shows its position, true neighbours, table size, known jams, isolation.

Large runs are decimated so the file stays small: at most ``max_frames`` frames (evenly spaced
samples, always the first and the last), and true links stored for at most ``max_link_rows``
(frame, i, j) rows in all (links then come from the nearest stored frame at or before t, and the
page says which). ``render`` returns what it kept, and the page's footer repeats it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd

from cosim.recording.folders import note_written

from .checks import n_agents, read_checked
from .load import DamagedRun, load_run

__all__ = ["render", "view_data"]


def _areas(cfg: dict, frames=()) -> list[dict]:
    from cosim.config import JammingConfig

    out = []
    for a in cfg.get("jamming", {}).get("areas", []):
        w = a.get("active_s")
        d = {"kind": a["kind"], "on": [w[0], w[1]] if w else [None, None]}
        area = JammingConfig.model_validate({"areas": [a]}).areas[0]
        if area.moves:  # where it is at every kept frame, as a displacement of its geometry
            d["offsets"] = area.offsets(np.asarray(frames, float)).reshape(-1, 2).round(3).tolist()
        if a["kind"] == "rect":
            d.update(min=a["min_m"], max=a["max_m"])
        elif a["kind"] == "disc":
            d.update(center=a["center_m"], radius=a["radius_m"])
        else:
            d.update(vertices=a["vertices_m"])
        out.append(d)
    return out


def _jammers(cfg: dict, frames) -> list[dict]:
    """Each jammer (sinr channel): behaviour, power and its position at every kept frame."""
    from cosim.models.radio import JammerPath

    out = []
    for jc in cfg.get("jammers", []):
        path = JammerPath.of(jc)
        q = path.at(np.asarray(frames, float)).reshape(-1, 2)
        out.append(
            {
                "behaviour": jc.get("behaviour", "constant"),
                "power_dbm": jc["power_dbm"],
                "path": path.pts.round(3).tolist(),
                "pos": q.round(3).tolist(),
            }
        )
    return out


def _true_links(sc, q: np.ndarray, t: float, z: np.ndarray | None = None):
    """The true links at t (a_ij >= P_T after jamming), as the recorder finds them."""
    from scipy.spatial import cKDTree

    from cosim.models.channel import communication_range
    from cosim.models.links import pair_links

    rng = communication_range(sc.channel) * (1 + 1e-9)
    pts = q if z is None else np.column_stack([q, z])
    pairs = cKDTree(pts).query_pairs(rng, output_type="ndarray") if len(q) > 1 else np.zeros((0, 2), int)
    if not len(pairs):
        return np.zeros((0, 3))
    pi, pj = pairs[:, 0], pairs[:, 1]
    _, _, _, _, phi, nb = pair_links(q, pi, pj, sc.channel, sc.areas_at(t), sc.a_factor, sc.g_factor, z)
    return np.column_stack([pi[nb], pj[nb], phi[nb]])


#: agent positions a page holds at most (agents x frames kept): about 23 bytes of page and 0.2 kB
#: of memory while it is made, each; past it, fewer frames are kept (meta.frames_limited_by_agents)
MAX_AGENT_FRAMES = 1_000_000


def view_data(
    run_dir: str | Path,
    max_frames: int = 1000,
    max_link_rows: int = 500_000,
    max_perceived_rows: int = 1_000_000,
    trail_s: float = 60.0,
) -> dict:
    """The page's data block for a run folder (see the module docstring)."""
    run = load_run(run_dir, tables=())
    try:
        agents = run.agents
        metrics = run.metrics
    except AttributeError as exc:
        raise DamagedRun(f"{run_dir}: {exc}") from None
    if not len(agents) or not len(metrics):
        raise DamagedRun(f"{run_dir}: holds no samples to view (run.json status {run.status!r})")
    cfg = run.config
    ts = np.sort(agents.t_s.unique())
    frames = ts
    n_agents = int(agents.agent.max()) + 1
    limited = max_frames * n_agents > MAX_AGENT_FRAMES and len(ts) * n_agents > MAX_AGENT_FRAMES
    if limited:  # the page's size and memory follow agents x frames
        max_frames = MAX_AGENT_FRAMES // n_agents
        if max_frames < 2:
            raise DamagedRun(f"{run_dir}: {n_agents:,} agents are too many to view: the page holds at most "
                             f"{MAX_AGENT_FRAMES:,} agent positions (2 frames need {2 * n_agents:,}); export the "
                             "trajectories instead (cosim export RUN --format csv)")
    if len(ts) > max_frames:
        frames = ts[np.unique(np.linspace(0, len(ts) - 1, max_frames).round().astype(int))]
    n = int(agents.agent.max()) + 1
    a = agents[agents.t_s.isin(frames)].sort_values(["t_s", "agent"])
    xy = a[["x_m", "y_m"]].to_numpy().reshape(len(frames), n, 2)
    cols = {c: a[c].to_numpy().reshape(len(frames), n) for c in ("n_neighbors", "n_table", "known_jams")}
    iso = a["isolated"].to_numpy().reshape(len(frames), n)
    zs = None
    if "z_m" in a.columns and a["z_m"].nunique() > 1:  # altitudes that differ: 3-D distances
        zs = a["z_m"].to_numpy(float).reshape(len(frames), n)
    links, step = _link_frames(cfg, xy, frames, max_link_rows, zs)
    m = metrics.sort_values("t_s")
    series = {"t": m.t_s.round(3).tolist(), "J_n": _nan_none(m.J_n), "r_n": _nan_none(m.r_n)}
    perceived, note_perceived = _from_packets(run, Path(run_dir), cfg, frames, series, max_perceived_rows)
    dest = cfg.get("destination", {})
    meta = {"name": cfg.get("name"), "engine": run.info.get("engine"), "seed": run.info.get("seed"),
            "status": run.status, "n": n, "sim_time_s": run.info.get("sim_time_s"),
            "P_T": cfg.get("channel", {}).get("reception_threshold"), "R_m": _comm_range(cfg),
            "frames_total": int(len(ts)), "frames_kept": int(len(frames)), "link_step": step,
            "frames_limited_by_agents": bool(limited),
            "link_frames": len(links), "trail_s": trail_s, "perceived": note_perceived,
            "stop_rule_s": run.info.get("stop_rule_first_met_s")}
    return {
        "meta": meta,
        "frames": [float(t) for t in frames],
        "pos": np.round(xy, 2).reshape(len(frames), -1).tolist(),
        "n_neighbors": cols["n_neighbors"].tolist(),
        "n_table": cols["n_table"].tolist(),
        "known_jams": cols["known_jams"].tolist(),
        "isolated": iso.astype(int).tolist(),
        "links": links,
        "areas": _areas(cfg, frames),
        "jammers": _jammers(cfg, frames),
        "destination": {"x": dest.get("position_m", [0, 0])[0], "y": dest.get("position_m", [0, 0])[1],
                        "side": dest.get("square_side_m", 4.0)},
        **_jam_events(run, Path(run_dir), cfg),
        "shared_list": run.info.get("engine") == "lockstep" or cfg.get("sharing", {}).get("mode") == "oracle",
        "series": series,
        "perceived": perceived,
    }


def _link_frames(cfg: dict, xy: np.ndarray, frames: np.ndarray, max_link_rows: int,
                 zs: np.ndarray | None = None) -> tuple[dict, int]:
    """The true links of every ``step``-th frame, ``step`` chosen so that the rows stay within
    ``max_link_rows`` (the densest of the first, middle and last frames sets it)."""
    from cosim.config import RunConfig
    from cosim.engines.scenario import build_scenario

    sc = build_scenario(RunConfig.model_validate(cfg))
    def z(k):
        return None if zs is None else zs[k]

    probe = {k: _true_links(sc, xy[k], float(frames[k]), z(k)) for k in sorted({0, len(frames) // 2, len(frames) - 1})}
    per_frame = max(max(len(v) for v in probe.values()), 1)
    step = max(1, int(np.ceil(per_frame * len(frames) / max_link_rows)))
    links = {}
    for k in range(0, len(frames), step):
        lk = probe[k] if k in probe else _true_links(sc, xy[k], float(frames[k]), z(k))
        links[str(k)] = [[int(i), int(j), round(float(p), 3)] for i, j, p in lk]
    return links, step


def _jam_events(run, run_dir: Path, cfg: dict) -> dict:
    """Detections and learned points as rows (t, agent, x, y), and the config's known points."""
    ev = run.events if (run_dir / "events.parquet").is_file() else pd.DataFrame(columns=["kind"])

    def rows(kind):
        return [[float(r.t_s), int(r.agent), float(r.jam_x_m), float(r.jam_y_m)]
                for r in ev[ev.kind == kind].itertuples()]

    known0 = [list(map(float, p)) for p in cfg.get("detection", {}).get("known_points_m", []) or []]
    return {"detections": rows("jam_detected"), "learned": rows("jam_learned"), "known0": known0}


_PACKET_COLUMNS = ["t_tx_s", "t_rx_s", "src", "dst", "kind", "delivered", "admitted", "quality_measured", "distance_m"]


def _from_packets(run, run_dir: Path, cfg: dict, frames: np.ndarray, series: dict, max_perceived_rows: int):
    """From the packet log (des): the delivery ratio per frame into ``series``, and the perceived
    links (the admitted beacons) when the log is whole and small enough; (perceived, its note)."""
    import pyarrow.parquet as pq

    none = "true links only: this run has no packet log"
    f = run_dir / "packets.parquet"
    if not f.is_file() or not pq.ParquetFile(f).metadata.num_rows or run.info.get("engine") != "des":
        return None, none
    pk = read_checked(f, "packets", n_agents(run.info), columns=_PACKET_COLUMNS)
    bins = np.append(frames, np.inf)
    idx = np.clip(np.searchsorted(bins, pk.t_tx_s.to_numpy(), side="right") - 1, 0, len(frames) - 1)
    in_range = pk.distance_m.to_numpy() <= _comm_range(cfg)
    sent = np.bincount(idx[in_range], minlength=len(frames))
    got = np.bincount(idx[in_range], weights=pk.delivered.to_numpy()[in_range], minlength=len(frames))
    series["delivery_t"] = [float(t) for t in frames]
    series["delivery"] = _nan_none(pd.Series(np.where(sent > 0, got / np.maximum(sent, 1), np.nan)))
    adm = pk[pk.admitted & (pk.kind == "beacon")]
    if len(adm) > max_perceived_rows or run.info.get("config", {}).get("logging", {}).get("packets") != "all":
        return None, ("true links only: the packet log is sampled or too large "
                      f"({len(adm):,} admitted beacons, limit {max_perceived_rows:,})")
    timeout = float(cfg["receiver"]["entry_timeout_s"])
    rows = np.column_stack([adm.t_rx_s.round(4), adm.t_tx_s.round(4), adm.dst, adm.src,
                            adm.quality_measured.round(4)]).tolist()
    note = f"perceived links from {len(adm):,} admitted beacons of the packet log (entry timeout {timeout:g} s)"
    return {"timeout_s": timeout, "rows": rows}, note


def _comm_range(cfg: dict) -> float:
    from cosim.models.channel import communication_range

    from .metrics import channel_params

    return float(communication_range(channel_params(cfg)))


def _nan_none(s: pd.Series) -> list:
    return [None if v != v else round(float(v), 5) for v in s.to_numpy(float)]


def render(run_dir: str | Path, out: str | Path | None = None, **options) -> tuple[Path, dict]:
    """Write the viewer of a run folder to ``out`` (default RUN/figures/view.html); returns the path
    and a summary (file size, frames kept, link frames, what the perceived view uses)."""
    data = view_data(run_dir, **options)
    out = Path(out) if out is not None else Path(run_dir) / "figures" / "view.html"
    out.parent.mkdir(parents=True, exist_ok=True)
    # inside <script>, "<" opens tags and comments ("<!--<script>" would swallow the page): every
    # <, > and & of the data as a JSON escape, which the page's JSON.parse reads back unchanged
    block = json.dumps(data, separators=(",", ":"))
    block = block.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    page = _PAGE.replace("/*DATA*/", block)
    tmp = out.with_name(out.name + ".tmp")  # a reader (or a signal) never meets half a page
    try:
        tmp.write_text(page)
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    note_written(out)
    info = {**data["meta"], "bytes": out.stat().st_size}
    return out, info


_PAGE = Path(__file__).with_name("view.html").read_text()
