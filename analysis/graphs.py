"""Who hears whom, as networkx graphs: ``Run.graph(t, kind, agent)`` and ``Run.graphs(every_s)``.

- ``kind = "true"``: the links of the recorded positions at the last sample at or before t, as the
  recorder counts them (a_ij >= P_T after jamming: metrics.parquet's true links); an undirected
  ``nx.Graph`` whose edges carry ``distance_m`` and ``quality`` (a_ij x the jamming factor).
- ``kind = "perceived"``: what the agents' neighbour tables held at t, from the packet log (des
  runs with ``logging.packets = "all"``): an edge i -> j of an ``nx.DiGraph`` when i admitted a
  beacon from j within ``receiver.entry_timeout_s`` before t, with that beacon's ``distance_m``,
  its measured ``quality`` and its ``age_s``.

Every node is an agent (``x_m``, ``y_m`` at that sample); ``agent`` keeps that agent's links only
(and their other ends). The graph's ``graph["t_s"]`` is the time it stands for.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["graph", "graphs"]

KINDS = ("true", "perceived")


def _positions(run, t: float) -> tuple[float, pd.DataFrame]:
    a = run.agents
    ts = np.sort(a.t_s.unique())
    k = int(np.searchsorted(ts, t + 1e-9, side="right")) - 1
    if k < 0:
        raise ValueError(f"t = {t:g} s: before the run's first sample ({ts[0]:g} s)")
    at = float(ts[k])
    return at, a[a.t_s == at].sort_values("agent")


def graph(run, t: float, kind: str = "true", agent: int | None = None):
    """The graph of who hears whom at t (see the module docstring)."""
    import networkx as nx

    if kind not in KINDS:
        raise ValueError(f"kind = {kind!r}: expected one of {', '.join(KINDS)}")
    at, rows = _positions(run, float(t))
    ids = rows.agent.to_numpy()
    if agent is not None and agent not in set(ids.tolist()):
        raise ValueError(f"agent = {agent}: not an agent of this run (0 ... {int(ids.max())})")
    g = nx.Graph() if kind == "true" else nx.DiGraph()
    g.graph.update(t_s=at if kind == "true" else float(t), kind=kind, sample_t_s=at)
    for i, x, y in zip(ids.tolist(), rows.x_m.tolist(), rows.y_m.tolist()):
        g.add_node(i, x_m=x, y_m=y)
    if kind == "true":
        _true_edges(run, g, rows, at)
    else:
        _perceived_edges(run, g, float(t))
    if agent is not None:  # its links only (both ways on a perceived graph), and their ends
        h = g.edge_subgraph([e for e in g.edges if agent in e[:2]]).copy()
        h.add_node(agent, **g.nodes[agent])
        h.graph.update(g.graph)
        g = h
    return g


def graphs(run, every_s: float, kind: str = "true") -> list:
    """``graph`` every ``every_s`` seconds from the first sample to the last."""
    if not every_s > 0:
        raise ValueError(f"every_s = {every_s!r}: must be > 0")
    ts = run.agents.t_s
    t0, t1 = float(ts.min()), float(ts.max())
    return [graph(run, float(t), kind) for t in np.arange(t0, t1 + 1e-9, every_s)]


def _true_edges(run, g, rows: pd.DataFrame, at: float) -> None:
    from cosim.config import RunConfig
    from cosim.engines.scenario import build_scenario

    from .view import _true_links

    sc = build_scenario(RunConfig.model_validate(run.config))
    q = rows[["x_m", "y_m"]].to_numpy(float)
    z = rows.z_m.to_numpy(float) if "z_m" in rows and rows.z_m.notna().all() else None
    ids = rows.agent.to_numpy()
    for i, j, phi in _true_links(sc, q, at, z).tolist():
        a, b = int(ids[int(i)]), int(ids[int(j)])
        d = float(np.hypot(*(q[int(i)] - q[int(j)])))
        g.add_edge(a, b, distance_m=d, quality=float(phi))


def _perceived_edges(run, g, t: float) -> None:
    import pyarrow.parquet as pq

    logging = (run.config.get("logging") or {}).get("packets", "all")
    f = Path(run.path) / "packets.parquet"
    whole = f.is_file() and pq.ParquetFile(f).metadata.num_rows > 0
    if run.info.get("engine") != "des" or logging != "all" or not whole:
        raise ValueError(f"{run.path}: kind = \"perceived\" needs a des run with logging.packets = \"all\" "
                         f"(this one: engine {run.info.get('engine')}, logging.packets = {logging!r})")
    timeout = float(run.config["receiver"]["entry_timeout_s"])
    pk = run.packets
    pk = pk[pk.admitted & (pk.kind == "beacon") & (pk.t_rx_s <= t) & (pk.t_rx_s > t - timeout)]
    last = pk.sort_values("t_rx_s").groupby(["dst", "src"], observed=True).tail(1)
    for i, j, d, qm, tr in zip(last.dst.tolist(), last.src.tolist(), last.distance_m.tolist(),
                               last.quality_measured.tolist(), last.t_rx_s.tolist()):
        g.add_edge(int(i), int(j), distance_m=float(d), quality=float(qm), age_s=float(t - tr))
