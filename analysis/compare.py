"""Compare runs: one row of numbers per run, and J_n / r_n overlaid."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from .load import load_run  # noqa: E402
from .metrics import summary  # noqa: E402

__all__ = ["compare_table", "compare_runs"]

COLUMNS = {
    "label": "run",
    "engine": "engine",
    "seed": "seed",
    "stop_rule_s": "stop rule (s)",
    "detections": "detections",
    "min_J_n": "min J_n",
    "final_J_n": "final J_n",
    "final_r_n_m": "final r_n (m)",
    "delivery_ratio": "delivery ratio",
    "packets_sent": "packets sent",
    "jam_latency_mean_s": "jam learning latency (s)",
}


def _label(path: Path, info: dict) -> str:
    name = info.get("config", {}).get("name", path.name)
    return f"{name} [{info.get('engine')}]"


def compare_table(run_dirs) -> pd.DataFrame:
    """One row per run: the summary numbers of cosim.analysis.metrics.summary."""
    rows = []
    for d in run_dirs:
        run = load_run(d, tables=("events", "metrics"))
        if "metrics" not in run.tables or not len(run.metrics):
            from .load import DamagedRun

            raise DamagedRun(f"{d}: holds no samples to compare (run.json status {run.info.get('status')!r})")
        s = summary(run)
        s["label"] = _label(Path(d), run.info)
        rows.append(s)
    return pd.DataFrame(rows)


def compare_runs(run_dirs, out: Path) -> tuple[str, Path]:
    """The comparison table as text, and the overlay figure written to ``out``."""
    df = compare_table(run_dirs)
    shown = df[list(COLUMNS)].rename(columns=COLUMNS)
    text = shown.to_string(index=False, float_format=lambda x: f"{x:.4g}", na_rep="-")
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    for d, label in zip(run_dirs, df.label):
        m = load_run(d, tables=("metrics",)).metrics
        a1.plot(m.t_s, m.J_n, lw=1.2, label=label)
        a2.plot(m.t_s, m.r_n, lw=1.2, label=label)
    for ax, name in ((a1, "J_n"), (a2, "r_n (m)")):
        ax.set_xlabel("t (s)")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    a1.set_title("Average communication quality J_n")
    a2.set_title("Average neighbour distance r_n")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return text, out
