"""Measures recomputed from a run's logs with ``models``: the check that metrics.parquet is right,
and the per-link and per-agent views the engine does not write.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from scipy.special import betaincinv

from cosim.config import ChannelConfig, JammingConfig
from cosim.models.channel import ChannelParams, communication_range, reception_probability
from cosim.models.links import link_state
from cosim.models.metrics import centroid, graph_measures, jn_rn, min_pair_distance

from .load import Run

__all__ = [
    "channel_params",
    "areas_at",
    "recompute_metrics",
    "link_delivery",
    "delivery_by_distance",
    "jam_learning",
    "summary",
    "clopper_pearson",
]


def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The exact (Clopper-Pearson) interval of a proportion, k successes of n trials: the
    alpha/2 and 1 - alpha/2 quantiles of Beta(k, n - k + 1) and Beta(k + 1, n - k) (0 and 1 at
    the ends), as ``scipy.stats.binomtest(k, n).proportion_ci(method="exact")`` gives it, but
    from ``scipy.special`` (scipy.stats takes longer to import than the rest of a run)."""
    alpha = (1.0 - confidence) / 2.0
    lo = 0.0 if k == 0 else float(betaincinv(k, n - k + 1, alpha))
    hi = 1.0 if k == n else float(betaincinv(k + 1, n - k, 1.0 - alpha))
    return lo, hi


def channel_params(cfg: dict) -> ChannelParams:
    """The channel of a run's config (run.json), through the config's own conversion."""
    return ChannelConfig.model_validate(cfg.get("channel", {})).params()


def areas_at(cfg: dict, t: float) -> tuple:
    """The jamming areas of a run's config that are on at time t, where they are at t."""
    jam = JammingConfig.model_validate(cfg.get("jamming", {}))
    return tuple(a.shape_at(t) for a in jam.areas if a.window()[0] <= t < a.window()[1])


def altitudes(g: pd.DataFrame) -> np.ndarray | None:
    """The altitudes of one sample's agents (sorted by agent) when they differ, else None (every
    distance is then 2-D, as the engines compute it)."""
    if "z_m" not in g.columns:
        return None
    z = g["z_m"].to_numpy(float)
    return z if len(z) and np.any(z != z[0]) else None


def recompute_metrics(run: Run) -> pd.DataFrame:
    """metrics.parquet's true measures, recomputed from agents.parquet and the config."""
    cfg = run.config
    p = channel_params(cfg)
    af, gf = cfg["jamming"]["a_factor"], cfg["jamming"]["g_factor"]
    rows = []
    for t, g in run.agents.groupby("t_s", sort=True):
        g = g.sort_values("agent")
        q = g[["x_m", "y_m"]].to_numpy()
        z = altitudes(g)
        ls = link_state(q, q, np.arange(len(q)), p, areas_at(cfg, t), af, gf, z)
        jn, rn = jn_rn(ls.phi, ls.r_m, ls.neighbor)
        n_links, n_comp, ac = graph_measures(ls.neighbor)
        c = centroid(q)
        rows.append(dict(t_s=t, J_n=jn, r_n=rn, n_links=n_links, n_components=n_comp, algebraic_connectivity=ac,
                         centroid_x_m=c[0], centroid_y_m=c[1],
                         min_pair_distance_m=min_pair_distance(q if z is None else np.column_stack([q, z]))))
    return pd.DataFrame(rows)


def link_delivery(run: Run) -> pd.DataFrame:
    """Per directed link: transmissions, deliveries, admissions, delivery ratio, mean distance."""
    pk = run.packets
    g = pk.groupby(["src", "dst"], observed=True)
    out = g.agg(sent=("delivered", "size"), delivered=("delivered", "sum"), admitted=("admitted", "sum"),
                jammed_fraction=("jammed", "mean"), mean_distance_m=("distance_m", "mean"),
                mean_delay_s=("delay_s", "mean")).reset_index()
    out["delivery_ratio"] = out.delivered / out.sent
    return out


LINK_CLASSES = ("unjammed", "jammed", "inside")


def delivery_by_distance(run: Run, bin_m: float = 10.0, confidence: float = 0.95) -> pd.DataFrame:
    """Delivered fraction per distance bin and link class, with Clopper-Pearson bounds and the
    paper model's mean probability in the bin.

    Classes: ``unjammed`` (model a(r)), ``jammed`` (the link touches an area, both
    ends outside: a(r) x a_factor), ``inside`` (an end inside an area: 0).
    """
    cfg = run.config
    p = channel_params(cfg)
    af = cfg["jamming"]["a_factor"]
    pk = run.packets[["distance_m", "delivered", "jammed", "inside", "p_receive"]].copy()
    pk["bin"] = (pk.distance_m // bin_m).astype(int)
    pk["link"] = np.where(pk.inside, "inside", np.where(pk.jammed, "jammed", "unjammed"))
    factor = {"unjammed": 1.0, "jammed": af, "inside": 0.0}
    rows = []
    for (cls, b), g in pk.groupby(["link", "bin"], sort=True):
        n, k = len(g), int(g.delivered.sum())
        lo, hi = clopper_pearson(k, n, confidence)
        model = reception_probability(g.distance_m.to_numpy(), p) * factor[cls]
        rows.append(dict(link=cls, distance_lo_m=b * bin_m, distance_mid_m=(b + 0.5) * bin_m,
                         n=n, delivered=k, ratio=k / n, ci_low=lo, ci_high=hi,
                         model_mean=float(model.mean()), p_receive_mean=float(g.p_receive.mean())))
    return pd.DataFrame(rows)


def jam_learning(run: Run) -> pd.DataFrame:
    """Per agent and jam point: when it was learned, from whom, after how many hops and how long."""
    ev = run.events
    det = ev[ev.kind == "jam_detected"][["t_s", "agent", "jam_x_m", "jam_y_m"]]
    det = det.rename(columns={"t_s": "t_detected_s", "agent": "detector"})
    le = ev[ev.kind == "jam_learned"][["t_s", "agent", "jam_x_m", "jam_y_m", "peer", "hops", "latency_s"]]
    le = le.rename(columns={"t_s": "t_learned_s"})
    return (
        le.merge(det, on=["jam_x_m", "jam_y_m"], how="left")
        .sort_values(["t_learned_s", "agent"])
        .reset_index(drop=True)
    )


def summary(run: Run) -> dict:
    """The numbers `cosim compare` tabulates for one run."""
    m = run.metrics
    # through the Run's attribute (read on first use), not its dict of tables read so far: a
    # lazily loaded Run (cosim.load, cosim.run) has read none yet
    ev = run.events if (Path(run.path) / "events.parquet").is_file() else pd.DataFrame(columns=["kind"])
    pc = run.info.get("packet_counts") or {}
    learned = ev[ev.kind == "jam_learned"] if len(ev) else ev
    cfg = run.config
    return {
        "run": str(run.path),
        "engine": run.info.get("engine"),
        "seed": run.info.get("seed"),
        "status": run.info.get("status"),
        "stop_rule_s": run.info.get("stop_rule_first_met_s"),
        "detections": int((ev.kind == "jam_detected").sum()) if len(ev) else 0,
        "min_J_n": float(np.nanmin(m.J_n)) if len(m) and m.J_n.notna().any() else float("nan"),
        "final_J_n": float(m.J_n.iloc[-1]) if len(m) else float("nan"),
        "final_r_n_m": float(m.r_n.iloc[-1]) if len(m) else float("nan"),
        "delivery_ratio": (pc["delivered_in_range"] / pc["candidates_in_range"])
        if pc.get("candidates_in_range")
        else float("nan"),
        "packets_sent": int(pc.get("transmissions", 0)),
        "jam_latency_mean_s": float(learned.latency_s.mean()) if len(learned) else float("nan"),
        "range_m": communication_range(channel_params(cfg)) if cfg else float("nan"),
    }
