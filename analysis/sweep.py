"""A sweep folder in pandas: per-grid-point statistics with confidence intervals, and their plot."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from . import plotting as _backend  # noqa: F401  (Agg, except in a Jupyter kernel)
from .metrics import clopper_pearson  # noqa: E402
from .plotting import lay_out_tight, save_atomic

__all__ = ["is_sweep", "load_sweep_summary", "grid_keys", "summarise", "plot_sweep", "sweep_dataset", "FIGURES"]

#: a sweep folder's figures, under a name pyarrow.dataset skips ("_" prefix)
FIGURES = "_figures"


def is_sweep(path: str | Path) -> bool:
    return (Path(path) / "sweep.json").is_file()


def load_sweep_summary(path: str | Path) -> tuple[dict, pd.DataFrame]:
    """(sweep.json, summary.parquet) of a sweep folder; DamagedRun (cosim.analysis.load) naming the file
    when either cannot be read."""
    from .load import DamagedRun

    p = Path(path)
    try:
        meta = json.loads((p / "sweep.json").read_text())
    except (OSError, ValueError) as exc:
        raise DamagedRun(f"{p / 'sweep.json'}: cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
    if not isinstance(meta, dict):
        raise DamagedRun(f"{p / 'sweep.json'}: not a cosim sweep record")
    try:
        df = pd.read_parquet(p / "summary.parquet")
    except FileNotFoundError:
        raise DamagedRun(f"{p / 'summary.parquet'}: missing") from None
    except Exception as exc:  # pyarrow raises several kinds for a damaged file
        raise DamagedRun(f"{p / 'summary.parquet'}: unreadable ({str(exc).splitlines()[0][:160]})") from None
    return meta, df


def grid_keys(meta: dict) -> list[str]:
    return list(meta.get("grid", {}))


_ARROW = {"Int64": "int64", "float64": "float64", "boolean": "bool", "string": "string"}


def sweep_dataset(path: str | Path, table: str = "metrics"):
    """One table of every run of a sweep as a ``pyarrow.dataset`` with typed hive partitions: the
    grid keys (typed from sweep.json's grid values) and ``seed`` (int64) become columns, and a
    filter on them opens only the matching runs' files. Runs whose file is missing or unreadable
    are left out (``cosim.analysis.load.load_runs`` says which)."""
    import pyarrow as pa
    import pyarrow.dataset as ds
    import pyarrow.parquet as pq

    from cosim.recording.sweep_summary import grid_dtype

    p = Path(path)
    meta, _ = load_sweep_summary(p)
    fields = [pa.field(k, pa.type_for_alias(_ARROW[grid_dtype(list(v))])) for k, v in meta.get("grid", {}).items()]
    fields.append(pa.field("seed", pa.int64()))
    files = []
    for f in sorted(p.rglob(f"{table}.parquet")):
        try:
            pq.ParquetFile(f)
        except Exception:  # unreadable: left out
            continue
        files.append(str(f))
    return ds.dataset(files, format="parquet", partitioning=ds.partitioning(pa.schema(fields), flavor="hive"),
                      partition_base_dir=str(p))


def _mean_ci(x: pd.Series, confidence: float) -> tuple[float, float, float]:
    x = x.dropna().astype(float)
    if len(x) == 0:
        return (np.nan, np.nan, np.nan)
    m = float(x.mean())
    if len(x) < 2:
        return (m, np.nan, np.nan)
    from scipy import stats  # here, when a t interval is asked for: it takes over a second to import

    lo, hi = stats.t.interval(confidence, len(x) - 1, loc=m, scale=stats.sem(x)) if x.std() > 0 else (m, m)
    return (m, float(lo), float(hi))


def summarise(df: pd.DataFrame, by: list[str], confidence: float = 0.95) -> pd.DataFrame:
    """Per grid point: runs, success rate (stop rule met) with a Clopper-Pearson interval, time to the
    destination over the successful runs with a t interval, detections and delivery ratio means."""
    rows = []
    groups = df.groupby(by, dropna=False, sort=True) if by else [((), df)]
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        done = g[g.status == "complete"]
        n, k = len(done), int(done.reached.sum())
        if n:
            rate, (lo, hi) = k / n, clopper_pearson(k, n, confidence)
        else:
            rate = lo = hi = np.nan
        t_m, t_lo, t_hi = _mean_ci(done.loc[done.reached, "stop_rule_s"], confidence)
        d_m, d_lo, d_hi = _mean_ci(done.detections, confidence)
        r_m, _, _ = _mean_ci(done.delivery_ratio, confidence)
        lost = done.agents_lost.astype(float) if "agents_lost" in done else pd.Series(dtype=float)
        l_m, l_lo, l_hi = _mean_ci(lost, confidence)
        t_lo, d_lo = max(0.0, t_lo) if t_lo == t_lo else t_lo, max(0.0, d_lo) if d_lo == d_lo else d_lo
        rows.append({**dict(zip(by, key)), "runs": len(g), "failed": int((g.status != "complete").sum()),
                     "success_rate": rate, "success_low": lo, "success_high": hi,
                     "time_to_destination_s": t_m, "time_low_s": t_lo, "time_high_s": t_hi,
                     "detections": d_m, "detections_low": d_lo, "detections_high": d_hi,
                     "delivery_ratio": r_m, "agents_lost": l_m,
                     "agents_lost_low": max(0.0, l_lo) if l_lo == l_lo else l_lo, "agents_lost_high": l_hi})
    return pd.DataFrame(rows)


def _key_label(key: str) -> str:
    """A grid key for an axis: its description from the config reference, and the key."""
    from cosim.config import RunConfig
    from cosim.config.reference import config_fields

    for dotted, f in config_fields(RunConfig):
        if dotted == key and f.description:
            words = f.description.split(";")[0].split(" (")[0]
            return f"{words[:60]}\n({key})"
    return key


def plot_sweep(path: str | Path, fmt: str = "png", dpi: int = 150) -> tuple[Path, pd.DataFrame]:
    """SWEEP/_figures/sweep.png (a folder pyarrow's dataset discovery skips, as it skips every
    name starting with "_" or "."): success rate, time to destination, detections and lost agents
    against the first grid key (one x range for all four), one line per combination of the other
    keys, with 95% intervals."""
    from .load import DamagedRun

    meta, df = load_sweep_summary(path)
    if not (df.status == "complete").any():
        raise DamagedRun(f"{path}: no finished run to plot yet ({len(df)} rows in summary.parquet, "
                         f"sweep.json status {meta.get('status')!r})")
    keys = grid_keys(meta)
    table = summarise(df, keys)
    out = Path(path) / FIGURES
    out.mkdir(exist_ok=True)
    fig, axes = plt.subplots(1, 4, figsize=(19, 4.5), sharex=True)
    x = keys[0] if keys else None
    others = keys[1:]
    series = table.groupby(others, sort=True) if others else [((), table)]
    for key, g in series:
        key = key if isinstance(key, tuple) else (key,)
        label = ", ".join(f"{k}={v}" for k, v in zip(others, key)) or "all runs"
        xs = g[x].to_numpy() if x else np.zeros(len(g))
        for ax, col, lo, hi in ((axes[0], "success_rate", "success_low", "success_high"),
                                (axes[1], "time_to_destination_s", "time_low_s", "time_high_s"),
                                (axes[2], "detections", "detections_low", "detections_high"),
                                (axes[3], "agents_lost", "agents_lost_low", "agents_lost_high")):
            y = g[col].to_numpy(float)
            err = np.vstack([y - g[lo].to_numpy(float), g[hi].to_numpy(float) - y])
            ax.errorbar(xs, y, yerr=np.nan_to_num(err), marker="o", capsize=3, label=label)
    names = ("stop rule met (fraction of runs)", "time to destination (s), runs that arrived",
             "jam detections per run", "agents lost per run")
    for ax, name in zip(axes, names):
        ax.set_xlabel(_key_label(x) if x else "")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].set_ylim(-0.05, 1.05)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"sweep {meta.get('name')}: {len(df)} runs, mean and 95% interval per grid point "
                 "(success: Clopper-Pearson; time, detections: t)")
    lay_out_tight(fig)
    path_png = out / f"sweep.{fmt}"
    save_atomic(lambda tmp: fig.savefig(tmp, dpi=dpi, format=Path(path_png).suffix[1:] or None), path_png)
    plt.close(fig)
    return path_png, table
