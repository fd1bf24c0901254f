"""The scenario library's table and findings in the README: runs every scenario of
experiments/scenarios/ on both engines under each back-off variant, and the scenario sweeps, and
prints what the README quotes.

    python tools/scenario_findings.py OUT_DIR [--big] [--jobs 2] [--variants shipped,retrace,...] [--turns]

runs (or reuses) under OUT_DIR; the default is every scenario as shipped, on both engines.
``--big`` adds swarm1000_hex. Everything it prints is measured by it.
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SCEN = ROOT / "experiments" / "scenarios"
#: the variants compared: the overrides each applies to a scenario as shipped
VARIANTS = {
    "shipped": [],
    "retrace": ['detection.backoff="retrace"', 'controller.gradient.direction="paper"'],
    "rejoin": ['detection.backoff="rejoin"', 'controller.gradient.direction="paper"'],
    "rejoin_unit": ['detection.backoff="rejoin"', 'controller.gradient.direction="unit"'],
}


def _one(args) -> dict:
    """Run one (scenario, variant, engine) into its folder (reused when complete); its outcome."""
    name, variant, engine, out = args
    from cosim.analysis.load import load_run
    from cosim.config import load_config
    from cosim.runs.outcomes import run_outcomes
    from cosim.runs.runner import run_experiment

    cfg = load_config(SCEN / f"{name}.toml", VARIANTS[variant] + [f'engine="{engine}"'])
    folder = Path(out) / name / variant / engine
    if not ((folder / "run.json").exists() and load_run(folder).info.get("status") == "complete"):
        run_experiment(cfg, folder, overwrite=True)
    run = load_run(folder)
    info = run.info
    row = {"scenario": name, "variant": variant, "engine": engine,
           "arrived_s": info.get("stop_rule_first_met_s"),
           "detections": int(info["event_counts"].get("jam_detected", 0)),
           "wall_s": info.get("wall_time_s"), **run_outcomes(folder, cfg)}
    row["max_speed_mps"] = float(np.hypot(run.agents.vx_mps, run.agents.vy_mps).max())
    ph = info.get("physics") or {}
    for k in ("collisions", "near_misses", "min_separation_m", "speed_p50_mps", "speed_p99_mps", "speed_max_mps",
              "accel_max_mps2"):
        row[k] = ph.get(k)
    return row


CAVITY = (190.0, -20.0, 250.0, 100.0)  # u_trap's U, inside its arms (x0, y0, x1, y1)
FIGS = ROOT / "docs" / "figures"


def _turn(args) -> dict:
    """u_trap with one turn rule on one engine: arrival, detections, agent-seconds in the U."""
    turn, engine, out = args
    from cosim.analysis.load import load_run
    from cosim.config import load_config
    from cosim.runs.runner import run_experiment

    folder = Path(out) / "u_trap_turn" / turn / engine
    if not ((folder / "run.json").exists() and load_run(folder).info.get("status") == "complete"):
        cfg = load_config(SCEN / "u_trap.toml", [f'engine="{engine}"', f'controller.movement.turn="{turn}"',
                                                 "localisation.enabled=false"])
        run_experiment(cfg, folder, overwrite=True)
    run = load_run(folder)
    a = run.agents
    x0, y0, x1, y1 = CAVITY
    inside = (a.x_m > x0) & (a.x_m < x1) & (a.y_m > y0) & (a.y_m < y1)
    h = float(a.t_s.drop_duplicates().diff().median())
    return {"turn": turn, "engine": engine, "arrived_s": run.info.get("stop_rule_first_met_s"),
            "detections": int(run.info["event_counts"].get("jam_detected", 0)),
            "agent_s_in_U": float(inside.sum() * h), "folder": str(folder)}


def _u_trap_figure(rows: list[dict]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon as Patch

    from cosim.analysis.load import load_run
    from cosim.config import load_config

    verts = load_config(SCEN / "u_trap.toml").jamming.areas[0].vertices_m
    lock = [r for r in rows if r["engine"] == "lockstep"]
    fig, axes = plt.subplots(1, len(lock), figsize=(4.2 * len(lock), 3.6), layout="constrained", sharey=True)
    for ax, r in zip(axes, lock):
        a = load_run(r["folder"]).agents
        ax.add_patch(Patch(verts, closed=True, color="tab:red", alpha=0.3))
        for _, g in a.groupby("agent"):
            ax.plot(g.x_m, g.y_m, lw=0.5, color="tab:blue")
        ax.plot(450, 0, "k*", ms=10)
        ax.set_title(f"{r['turn']}: " + (f"arrives at {r['arrived_s']:.0f} s" if r["arrived_s"] else "never arrives"),
                     fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlim(-100, 520)
        ax.set_ylim(-200, 250)
        ax.set_xlabel("x (m)")
    axes[0].set_ylabel("y (m)")
    fig.suptitle("u_trap, lockstep: 20 agents meet a U across their path (900 s)", fontsize=10)
    FIGS.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGS / "scenario_u_trap.png", dpi=110)
    plt.close(fig)


def _sweep_figures(tables: dict) -> None:
    """docs/figures/scenario_backoff.png and scenario_moving_area.png from the sweeps' summaries."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    FIGS.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.4), layout="constrained")
    for ax, (name, label) in zip(axes, [("scenario_backoff", "swarm20_hex"), ("scenario_backoff_50", "swarm50_disc"),
                                        ("scenario_backoff_200", "swarm200_hex")]):
        if name not in tables:
            continue
        t = tables[name].reset_index()
        labels = [f"{b}\n{d}" for b, d in zip(t["detection.backoff"], t["controller.gradient.direction"])]
        x = np.arange(len(t))
        ax.bar(x - 0.2, t.outside_per_run, 0.4, label="detections outside every area, per run")
        ax.bar(x + 0.2, t.by_lost_per_run, 0.4, label="... made by agents lost at the end")
        for k, r in t.iterrows():
            ax.text(x[k], max(r.outside_per_run, r.by_lost_per_run) + 5, f"{int(r.arrived)}/{int(r.runs)}", ha="center",
                    fontsize=8)
        ax.set_xticks(x, labels, fontsize=7)
        ax.set_title(f"{label} (arrived / runs above the bars)", fontsize=9)
    axes[0].legend(fontsize=7)
    axes[0].set_ylabel("per run")
    fig.savefig(FIGS / "scenario_backoff.png", dpi=110)
    plt.close(fig)
    if "moving_area" not in tables:
        return
    t = tables["moving_area"].reset_index()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.4), layout="constrained")
    for (ttl, d), g in t.groupby(["detection.jam_point_ttl_s", "controller.gradient.direction"]):
        lab = f"TTL {ttl:g} s, {d} gradient"
        a1.plot(g.speed_mps, g.arrived / g.runs, "o-", label=lab)
        a2.plot(g.speed_mps, g.loc_error_end_m, "o-", label=lab)
    a1.set_xlabel("disc speed (m/s)")
    a1.set_ylabel("fraction of runs arrived by 500 s")
    a2.set_xlabel("disc speed (m/s)")
    a2.set_ylabel("median centre error at 500 s (m)")
    a2.set_yscale("log")
    a1.legend(fontsize=7)
    fig.suptitle("moving_area_crossing: a 30 m disc across the path (5 seeds per point)", fontsize=10)
    fig.savefig(FIGS / "scenario_moving_area.png", dpi=110)
    plt.close(fig)


def _sweeps(out: Path) -> None:
    import cosim

    tables = {}
    for name in ("scenario_backoff", "scenario_backoff_50", "scenario_backoff_200", "moving_area"):
        folder = out / name
        if not (folder / "summary.parquet").exists():
            cosim.sweep(ROOT / "experiments" / "sweeps" / f"{name}.toml", out=folder)
        df = pd.read_parquet(folder / "summary.parquet")
        keys = [c for c in df.columns if "." in c]
        if name == "moving_area":
            def speed(v):
                return round(float(np.hypot(*json.loads(v)[0]["velocity_mps"])), 2)

            df["speed_mps"] = df["jamming.areas"].map(speed)
            keys = ["speed_mps"] + [k for k in keys if k != "jamming.areas"]
        g = df.groupby(keys)
        t = g.agg(
            runs=("run", "size"),
            arrived=("reached", "sum"),
            median_arrival_s=("stop_rule_s", "median"),
            median_detections=("detections", "median"),
            outside_per_run=("detections_outside", "mean"),
            by_lost_per_run=("detections_by_lost", "mean"),
            runs_losing_agents=("agents_lost", lambda s: (s > 0).sum()),
            loc_error_end_m=("loc_centre_error_m", "median"),
            loc_iou_end=("loc_iou", "median"),
        )
        tables[name] = t
        print(f"\n## {name} ({len(df)} runs)")
        print(t.round(2).to_string())
    _sweep_figures(tables)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--big", action="store_true", help="also swarm1000_hex")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--variants", default="shipped", help=f"comma-separated, of {', '.join(VARIANTS)}")
    ap.add_argument("--turns", action="store_true", help="also u_trap under each turn rule")
    ap.add_argument("--sweeps", action="store_true", help="also the scenario sweeps (scenario_backoff, moving_area)")
    a = ap.parse_args()
    names = sorted(p.stem for p in SCEN.glob("*.toml") if a.big or p.stem != "swarm1000_hex")
    tasks = [(n, v, e, str(a.out)) for n in names for v in a.variants.split(",") for e in ("des", "lockstep")]
    with ProcessPoolExecutor(a.jobs) as ex:
        rows = list(ex.map(_one, tasks))
    df = pd.DataFrame(rows)
    a.out.mkdir(parents=True, exist_ok=True)
    df.to_parquet(a.out / "scenarios.parquet")
    pd.set_option("display.width", 250)
    cols = [
        "scenario",
        "variant",
        "engine",
        "arrived_s",
        "detections",
        "detections_outside",
        "detections_by_lost",
        "agents_lost",
        "collisions",
        "near_misses",
        "min_separation_m",
        "speed_p50_mps",
        "speed_p99_mps",
        "speed_max_mps",
        "accel_max_mps2",
        "loc_centre_error_m",
        "loc_iou",
        "loc_within_10m_s",
        "wall_s",
    ]
    print(df[[c for c in cols if c in df]].to_string(index=False))
    if a.sweeps:
        _sweeps(a.out)
    if not a.turns:
        return
    with ProcessPoolExecutor(a.jobs) as ex:
        turns = list(
            ex.map(
                _turn,
                [
                    (t, e, str(a.out))
                    for t in ("clockwise", "counterclockwise", "adaptive")
                    for e in ("lockstep", "des")
                ],
            )
        )
    print("\n## u_trap: the turn direction")
    print(pd.DataFrame(turns).drop(columns="folder").to_string(index=False))
    _u_trap_figure(turns)


if __name__ == "__main__":
    main()
