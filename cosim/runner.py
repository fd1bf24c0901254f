"""Run one experiment: pick the engine, open the run folder, close it on every way out.

``run_experiment(cfg, out_dir)`` returns the final run.json content. On an
exception the run is marked ``failed`` with the error, on KeyboardInterrupt
(SIGINT, and SIGTERM through the CLI) ``interrupted``; in both cases the
Parquet writers are closed so every file reads, and the exception propagates.
"""

from __future__ import annotations

import time
import traceback
from pathlib import Path

from .config import RunConfig, config_to_dict
from .recorder import Recorder, RunFolder
from .scenario import build_scenario

__all__ = ["run_experiment", "default_run_dir", "EngineUnavailable"]

TABLES = ("agents", "events", "metrics")


class EngineUnavailable(Exception):
    """The requested engine does not exist yet."""


def default_run_dir(cfg: RunConfig, root: Path = Path("runs")) -> Path:
    """runs/<name>/<YYYYmmdd-HHMMSS>-seed<N>[-k], never an existing folder."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    base = root / cfg.name / f"{stamp}-seed{cfg.seed}"
    path, k = base, 1
    while path.exists():
        k += 1
        path = base.with_name(f"{base.name}-{k}")
    return path


def run_experiment(cfg: RunConfig, out_dir: Path) -> dict:
    """Run ``cfg`` into ``out_dir`` with its engine; returns the final run info."""
    if cfg.engine == "des":
        raise EngineUnavailable(
            "engine 'des' (the event-driven co-simulation) is not built yet; use --engine lockstep"
        )
    from .lockstep import run_lockstep

    sc = build_scenario(cfg)
    folder = RunFolder(out_dir, config_to_dict(cfg), cfg.seed, cfg.engine, TABLES, cfg.output.row_group_rows)
    rec = Recorder(folder, sc, cfg.time.stop_at_rule)
    t_reached = 0.0
    try:
        t_reached = run_lockstep(cfg, sc, rec)
    except KeyboardInterrupt:
        folder.finish("interrupted", rec.last_metrics.get("t_s", 0.0), error="interrupted by signal",
                      **_summary(rec))
        raise
    except Exception as exc:
        folder.finish("failed", rec.last_metrics.get("t_s", 0.0),
                      error=f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}", **_summary(rec))
        raise
    return folder.finish("complete", t_reached, **_summary(rec))


def _summary(rec: Recorder) -> dict:
    m = rec.last_metrics
    return {
        "stop_rule_first_met_s": rec.stop_rule_first_met_s,
        "event_counts": dict(rec.counts),
        "final": {k: m.get(k) for k in ("t_s", "J_n", "r_n", "n_links", "n_components")} if m else {},
    }
