"""The agreed turn (cosim.protocols.agreed_turn) against the clockwise and the per-agent adaptive
turn: Fig 6 co-simulated on the paper's channel and on the shared radio channel, and the U trap
on the paper's channel. Per run: arrival (the stop rule), jam detections, agents lost at the end;
with the protocol, how the swarm agreed (per encounter: proposals, agents that turned with the
winning one, seconds from the proposal to the last adoption, largest hop count).

    python tools/turn_agreement.py OUT_DIR [--seeds 3] [--workers 2] [--variants 2 --merge OLD.csv]

It prints a Markdown table per scenario (docs/findings.md, "An agreed turn direction").
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SCENARIOS = {
    "Fig 6 (cosim), paper channel": ROOT / "experiments/paper/fig6_cosim.toml",
    "Fig 6, shared channel (sinr)": ROOT / "experiments/radio/fig6_sinr.toml",
    "U trap, paper channel": ROOT / "experiments/scenarios/u_trap.toml",
}
PROTOCOL = "cosim.protocols.agreed_turn:AgreedTurn"
VARIANTS = {
    "clockwise": {"controller.movement.turn": "clockwise"},
    "adaptive (per agent)": {"controller.movement.turn": "adaptive"},
    "adaptive + AgreedTurn": {"controller.movement.turn": "adaptive", "protocols": [PROTOCOL]},
}


def one(args):
    scenario, variant, seed, out = args
    import pandas as pd

    import cosim
    from cosim.config import load_config
    from cosim.runs.outcomes import run_outcomes

    over = {**VARIANTS[variant], "seed": seed}
    run = cosim.run(SCENARIOS[scenario], out, overrides=over, overwrite=True, progress=False)
    info = run.info
    row = {"scenario": scenario, "variant": variant, "seed": seed,
           "arrived_s": info.get("stop_rule_first_met_s"),
           "detections": int(info["event_counts"].get("jam_detected", 0)),
           "lost": run_outcomes(Path(out), load_config(SCENARIOS[scenario], over)).get("agents_lost")}
    if (Path(out) / "protocol.parquet").exists():
        t = pd.read_parquet(Path(out) / "protocol.parquet")
        proposed = t[t.event == "proposed"]
        turned = t[t.event == "turned"]
        adopted = t[t.event == "adopted"]
        row["proposals"] = len(proposed)
        # the encounters: each proposal that some agent turned with (its proposer and time)
        enc = []
        for (who, t0), rows in turned.groupby(["proposer", "t_proposed"]):
            ad = adopted[(adopted.proposer == who) & (adopted.t_proposed == t0)]
            enc.append({"agents": int(rows.agent.nunique()),
                        "spread_s": float(ad.t_s.max() - t0) if len(ad) else 0.0,
                        "hops": int(ad.hops.max()) if len(ad) else 0})
        row["encounters"] = json.dumps(enc)
        # agents that turned, in an encounter, with a sense other than the one its proposal said:
        # never by construction; what is measured is whether one encounter had two proposals
        pts = turned.groupby(["jam_x_m", "jam_y_m"]).proposer.nunique()
        row["split_encounters"] = int((pts > 1).sum())
    return row


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--variants", help="only these variants (their numbers in VARIANTS, comma-separated)")
    ap.add_argument("--merge", help="a turn_agreement.csv of an earlier run: its rows of the variants "
                                    "not run now go into the tables")
    a = ap.parse_args(argv)
    import pandas as pd

    only = None if a.variants is None else {int(x) for x in a.variants.split(",")}
    jobs = [(s, v, seed, str(Path(a.out) / f"{k}-{j}-seed{seed}"))
            for k, s in enumerate(SCENARIOS) for j, v in enumerate(VARIANTS) for seed in range(1, a.seeds + 1)
            if only is None or j in only]
    with ProcessPoolExecutor(a.workers) as ex:
        rows = list(ex.map(one, jobs))
    df = pd.DataFrame(rows)
    if a.merge:
        old = pd.read_csv(a.merge)
        old = old[~old.variant.isin(set(df.variant))]
        order = {v: j for j, v in enumerate(VARIANTS)}
        df = pd.concat([old, df], ignore_index=True)
        df = df.sort_values(["scenario", "variant", "seed"], key=lambda c: c.map(order) if c.name == "variant" else
                            c.map({s: k for k, s in enumerate(SCENARIOS)}) if c.name == "scenario" else c)
    df.to_csv(Path(a.out) / "turn_agreement.csv", index=False)
    for scenario, d in df.groupby("scenario", sort=False):
        print(f"\n### {scenario} ({a.seeds} seeds)\n")
        print("| turn | arrived | arrival (s), median | detections, median (range) | agents lost (total) |")
        print("|---|---|---|---|---|")
        for variant, v in d.groupby("variant", sort=False):
            arr = v.arrived_s.dropna()
            med = f"{arr.median():.1f}" if len(arr) else "-"
            print(f"| {variant} | {len(arr)}/{len(v)} | {med} | {int(v.detections.median())} "
                  f"({v.detections.min()}-{v.detections.max()}) | {int(v.lost.fillna(0).sum())} |")
        p = d[d.variant == "adaptive + AgreedTurn"]
        if len(p):
            encs = [e for s in p.encounters for e in json.loads(s)]
            if encs:
                print(f"\nAgreement: {len(encs)} encounters over {len(p)} runs, "
                      f"{int(p.proposals.sum())} proposals; agents turning with each encounter's proposal: "
                      f"median {pd.Series([e['agents'] for e in encs]).median():.0f}; "
                      f"seconds from the proposal to its last adoption: median "
                      f"{pd.Series([e['spread_s'] for e in encs]).median():.1f}, max "
                      f"{max(e['spread_s'] for e in encs):.1f}; largest hop count "
                      f"{max(e['hops'] for e in encs)}; encounters with two proposals turned on: "
                      f"{int(p.split_encounters.sum())}")


if __name__ == "__main__":
    main()
