"""The shared channel's findings in the README: runs the radio scenarios and sweeps, prints the
tables, writes the figures into docs/figures/.

    python tools/radio_findings.py OUT_DIR          # runs (or reuses) everything under OUT_DIR

Everything it prints is measured by it; the README quotes its output.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cosim  # noqa: E402
from cosim.analysis.load import load_run  # noqa: E402

FIGS = ROOT / "docs" / "figures"


def _sweep(out: Path, name: str) -> pd.DataFrame:
    sweep = out / name
    if not (sweep / "summary.parquet").exists():
        cosim.sweep(ROOT / "experiments" / "sweeps" / f"{name}.toml", out=sweep)
    return pd.read_parquet(sweep / "summary.parquet")


def _per_point(df: pd.DataFrame, key: str, sweep: Path | None) -> pd.DataFrame:
    rows = []
    for value, g in df.groupby(key, sort=False):
        on = []
        if sweep is not None:
            for run in g.run:
                info = load_run(sweep / run).info
                on += [j["emitting_fraction"] for j in info.get("jammers", [])]
        rows.append({
            key: value, "runs": len(g), "arrived": f"{int(g.reached.sum())}/{len(g)}",
            "arrival_median_s": g.stop_rule_s.median(), "detections_median": g.detections.median(),
            "agents_lost_total": int(g.agents_lost.sum()),
            "delivery_in_R_median": round(float(g.delivery_ratio.median()), 4),
            "lost_sinr_median": g.lost_sinr.median() if "lost_sinr" in g and g.lost_sinr.notna().any() else None,
            "dropped_busy_median": g.dropped_busy.median() if g.dropped_busy.notna().any() else None,
            "jammer_on_mean": round(float(np.mean(on)), 4) if on else None,
        })
    return pd.DataFrame(rows)


def behaviours_table(out: Path) -> pd.DataFrame:
    """Each jammer behaviour on fig6_sinr (10 seeds), and the paper channel's fig6_cosim on the same
    seeds (its jamming square in place of the jammer)."""
    jb = _sweep(out, "jammer_behaviours")
    t = _per_point(jb, "jammers.0.behaviour", out / "jammer_behaviours")
    base = []
    for seed in sorted(jb.seed.unique()):
        folder = out / "fig6_cosim_seeds" / f"seed={seed}"
        if not (folder / "run.json").exists():
            cosim.run(ROOT / "experiments" / "paper" / "fig6_cosim.toml", out=folder, seed=int(seed),
                      overrides={"logging.packets": "counters"})
        info = load_run(folder).info
        from cosim.runs.outcomes import run_outcomes  # the sweep summary's own measures of a run folder

        base.append(
            {
                "jammers.0.behaviour": "(paper channel, square area)",
                "reached": info["stop_rule_first_met_s"] is not None,
                "stop_rule_s": info["stop_rule_first_met_s"],
                "detections": info["event_counts"].get("jam_detected", 0),
                "agents_lost": run_outcomes(folder, load_config_of(folder)).get("agents_lost", 0),
                "delivery_ratio": info["packet_counts"]["delivered_in_range"]
                / info["packet_counts"]["candidates_in_range"],
                "lost_sinr": np.nan,
                "dropped_busy": np.nan,
            }
        )
    b = _per_point(pd.DataFrame(base), "jammers.0.behaviour", None)
    return pd.concat([b, t], ignore_index=True).rename(columns={"jammers.0.behaviour": "jammer"})


def load_config_of(folder: Path):
    from cosim.config import parse_config

    return parse_config(load_run(folder).config)


def moving_table(out: Path) -> pd.DataFrame:
    mj = _sweep(out, "moving_jammer")
    return _per_point(mj, "jammers.0.speed_mps", out / "moving_jammer")


def aloha_curve(out: Path) -> pd.DataFrame:
    sweep = out / "aloha_curve"
    if not (sweep / "summary.parquet").exists():
        cosim.sweep(ROOT / "experiments" / "sweeps" / "aloha_curve.toml", out=sweep)
    summary = pd.read_parquet(sweep / "summary.parquet")
    n, T = 41, 25 * 8 / 200e3
    rows = []
    for _, row in summary.iterrows():
        run = load_run(sweep / row.run)
        pk = run.packets
        period = float(row["beacon.period_s"])
        lam = 1 / period
        G = n * lam * T
        at_c = pk[(pk.dst == 0) & (pk.src != 0)]
        ok = int((at_c.cause == "received").sum())
        duration = float(run.info["sim_time_s"])
        q = math.exp(-lam * T) / (1 + lam * T)
        rows.append(
            {
                "G": round(G, 3),
                "S_measured": ok * T / duration,
                "S_exact": (n - 1) * lam / (1 + lam * T) * T * q ** (n - 1),
                "S_textbook": G * math.exp(-2 * G),
                "packets_at_centre": len(at_c),
            }
        )
    return pd.DataFrame(rows).sort_values("G")


def congestion(out: Path) -> pd.DataFrame:
    sweep = out / "congestion"
    if not (sweep / "summary.parquet").exists():
        cosim.sweep(ROOT / "experiments" / "sweeps" / "congestion.toml", out=sweep)
    summary = pd.read_parquet(sweep / "summary.parquet")
    rows = []
    for _, row in summary.sort_values("beacon.period_s", ascending=False).iterrows():
        run = load_run(sweep / row.run)
        pc, m = run.info["packet_counts"], run.metrics
        late = m[m.t_s >= 30]
        rows.append(
            {
                "beacon_hz": round(1 / float(row["beacon.period_s"])),
                "generated": pc["generated"],
                "on_air": pc["transmissions"],
                "dropped_busy": pc["dropped_busy"],
                "dropped_queue": pc["dropped_queue"],
                "delivery_in_R": round(pc["delivered_in_range"] / pc["candidates_in_range"], 4),
                "lost_sinr_share": round(pc["rx_sinr"] / pc["candidates_in_range"], 4),
                "table_per_agent": round(float(late.n_table_entries.mean()) / 200, 1),
                "true_neighbours_per_agent": round(float(2 * late.n_links.mean() / 200), 1),
                "mean_entry_age_ms": round(1000 * float(late.mean_entry_age_s.mean()), 1),
                "final_J_n": round(float(m.J_n.iloc[-1]), 4),
                "detections": int(row.detections),
                "wall_s": round(float(row.wall_time_s), 1),
            }
        )
    return pd.DataFrame(rows)


def figures(out: Path, curve: pd.DataFrame) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cosim.analysis.radio import plot_delivery_by_cause, plot_sinr_map

    FIGS.mkdir(parents=True, exist_ok=True)
    run = load_run(out / "fig6_sinr")
    p, _ = plot_delivery_by_cause(run, out)
    p.replace(FIGS / "radio_delivery_by_cause.png")
    p, _ = plot_sinr_map(run, out)
    p.replace(FIGS / "radio_sinr_map.png")
    fig, ax = plt.subplots(figsize=(6.4, 4.4), layout="constrained")
    g = np.linspace(0.01, 3.2, 300)
    ax.plot(g, g * np.exp(-2 * g), color="black", label=r"textbook $S = G e^{-2G}$")
    ax.plot(curve.G, curve.S_exact, "s--", color="gray", mfc="none", label="exact for 41 agents with dead time")
    ax.plot(curve.G, curve.S_measured, "o", color="tab:red", label="measured at the listening centre")
    ax.set_xlabel("offered load G")
    ax.set_ylabel("throughput S at the centre")
    ax.set_title("Pure ALOHA on the shared channel (sweeps/aloha_curve.toml)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(FIGS / "radio_aloha.png", dpi=130)
    plt.close(fig)


def main(argv):
    out = Path(argv[0]) if argv else Path("runs") / "radio_findings"
    out.mkdir(parents=True, exist_ok=True)
    pd.set_option("display.width", 200)
    t = behaviours_table(out)
    print("## jammer behaviours (10 seeds each)\n" + t.to_string(index=False))
    print("\n## moving jammer (10 seeds per speed)\n" + moving_table(out).to_string(index=False))
    c = aloha_curve(out)
    print("\n## aloha\n" + c.round(4).to_string(index=False))
    g = congestion(out)
    print("\n## congestion\n" + g.to_string(index=False))
    figures(out, c)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
