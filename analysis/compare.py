"""Compare runs: one row of numbers per run, and J_n / r_n overlaid."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from . import plotting as _backend  # noqa: F401  (Agg, except in a Jupyter kernel)
from .load import load_run  # noqa: E402
from .metrics import summary  # noqa: E402
from .plotting import lay_out_tight, save_atomic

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
    return f"{name} [{info.get('engine')}, seed {info.get('seed')}]"


def _unique(labels: list[str], dirs: list[Path]) -> list[str]:
    """Labels made unique by the run folder's name where two runs would read the same."""
    return [f"{lab} {Path(d).name}" if labels.count(lab) > 1 else lab for lab, d in zip(labels, dirs)]


def compare_table(run_dirs, labels: list[str] | None = None) -> pd.DataFrame:
    """One row per run: the summary numbers of cosim.analysis.metrics.summary; ``label`` is the
    config's name, engine and seed (and the folder's name where those repeat) unless ``labels``
    are given."""
    run_dirs = list(run_dirs)
    if labels is not None and len(labels) != len(run_dirs):
        raise ValueError(f"{len(labels)} labels for {len(run_dirs)} runs")
    rows = []
    for d in run_dirs:
        run = load_run(d, tables=("events", "metrics"))
        if "metrics" not in run.tables or not len(run.metrics):
            from .load import DamagedRun

            raise DamagedRun(f"{d}: holds no samples to compare (run.json status {run.info.get('status')!r})")
        s = summary(run)
        s["label"] = _label(Path(d), run.info)
        rows.append(s)
    df = pd.DataFrame(rows)
    df["label"] = list(labels) if labels is not None else _unique(list(df.label), run_dirs)
    return df


def config_differences(configs: list[dict]) -> list[str]:
    """The dotted keys whose values are not the same in every one of ``configs`` (sorted)."""

    def flat(d, prefix=""):
        out = {}
        for k, v in (d or {}).items():
            if isinstance(v, dict):
                out.update(flat(v, f"{prefix}{k}."))
            else:
                out[f"{prefix}{k}"] = v
        return out

    flats = [flat(c) for c in configs]
    keys = set().union(*flats) if flats else set()
    return sorted(k for k in keys if len({repr(f.get(k)) for f in flats}) > 1)


def compare_runs(run_dirs, out: Path | None = None, labels: list[str] | None = None) -> tuple[str, Path]:
    """The comparison table as text, and the overlay figure written to ``out`` (default:
    compare.png next to the first run folder)."""
    run_dirs = list(run_dirs)
    df = compare_table(run_dirs, labels)
    if out is None:
        out = Path(run_dirs[0]).resolve().parent / "compare.png"
    shown = df[list(COLUMNS)].rename(columns=COLUMNS)
    text = shown.to_string(index=False, float_format=lambda x: f"{x:.4g}", na_rep="-")
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.4))
    runs = [load_run(d, tables=("metrics",)) for d in run_dirs]
    diff = config_differences([r.info.get("config", {}) | {"engine": r.info.get("engine"), "seed": r.info.get("seed")}
                               for r in runs])
    for r, label in zip(runs, df.label):
        m = r.metrics
        a1.plot(m.t_s, m.J_n, lw=1.2, label=label)
        a2.plot(m.t_s, m.r_n, lw=1.2, label=label)
    for ax, name in ((a1, "J_n"), (a2, "r_n (m)")):
        ax.set_xlabel("t (s)")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    a1.set_title("Average communication quality J_n")
    a2.set_title("Average neighbour distance r_n")
    what = ("the runs differ in: " + ", ".join(diff[:6]) + (f" and {len(diff) - 6} more keys" if len(diff) > 6 else "")
            if diff else "the runs have the same config, engine and seed")
    fig.suptitle(what, fontsize=9)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    lay_out_tight(fig)
    save_atomic(lambda tmp: fig.savefig(tmp, dpi=120, format=Path(out).suffix[1:] or None), out)
    plt.close(fig)
    return text, out
