"""Will a run fit in this machine's memory? An estimate from the config, checked before anything runs.

The des engine keeps dense per-link neighbour tables (``cosim.des.tables``): an entry slot of
7 float64 fields, a pending slot of 8, a read counter and two flags per ordered pair of agents,
plus three per-link integers when ``receiver.quality = "prr"``. The lockstep engine with
``lockstep.update = "synchronous"`` builds the (n, n) link state of every pair at once (about
10 float64 arrays). Everything else grows with the agents or the links in range, and the
Parquet writers hold at most ``output.row_group_rows`` rows per table. A run whose estimate is
above the memory available is refused with the estimate, instead of failing (or swapping) after
minutes.
"""

from __future__ import annotations

import os

from .config import ConfigError, RunConfig

__all__ = ["memory_estimate", "available_memory", "check_fits", "BASE_BYTES"]

#: the interpreter, numpy, pandas, pyarrow, scipy and simpy imported, and the writers open
BASE_BYTES = 250 * 2**20
DES_BYTES_PER_PAIR = (7 + 8 + 1) * 8 + 2  # entry + pending slots, jams_read, two listed flags
PRR_BYTES_PER_PAIR = 3 * 8
LOCKSTEP_SYNC_BYTES_PER_PAIR = 10 * 8


def memory_estimate(cfg: RunConfig) -> tuple[int, str]:
    """(bytes, what dominates) for a run of ``cfg``."""
    n = cfg.n_agents
    pairs = n * n
    if cfg.engine == "des":
        per = DES_BYTES_PER_PAIR + (PRR_BYTES_PER_PAIR if cfg.receiver.quality == "prr" else 0)
        what = f"the des engine's neighbour tables, {per} bytes per pair of agents"
    elif cfg.lockstep.update == "synchronous":
        per = LOCKSTEP_SYNC_BYTES_PER_PAIR
        what = f"the synchronous lockstep's link state, {per} bytes per pair of agents"
    else:
        per = 0
        what = "the interpreter and the libraries"
    extra = _sinr_bytes(cfg) if cfg.engine == "des" and cfg.medium.channel == "sinr" else 0
    return BASE_BYTES + per * pairs + 2000 * n + extra, what


#: the shared channel: bytes per (transmission, candidate) link held while the transmission is on
#: air or waiting to be resolved (its link arrays and received powers), and how many are held at most
SINR_BYTES_PER_LINK = 200
SINR_HELD_TRANSMISSIONS = 1024


def _sinr_bytes(cfg: RunConfig) -> int:
    """The shared channel: per-link shadowing (two float64 per pair, when on), and the
    transmissions held, each with a link per candidate (counted at the start positions)."""
    import numpy as np
    from scipy.spatial import cKDTree

    from cosim.models.radio import params_from_config, reach_m

    n = cfg.n_agents
    q = np.asarray(cfg.swarm.positions_m, float).reshape(-1, 2)
    tree = cKDTree(q)
    links = int(tree.count_neighbors(tree, reach_m(params_from_config(cfg.medium.sinr)))) - n if n > 1 else 0
    per_tx = max(links / max(n, 1), 1.0)
    shadow = 16 * n * n if cfg.medium.sinr.shadowing_sigma_db > 0 else 0
    return int(shadow + SINR_HELD_TRANSMISSIONS * per_tx * SINR_BYTES_PER_LINK)


def available_memory() -> int | None:
    """Memory available to a new process (MemAvailable of /proc/meminfo, else the physical
    memory), in bytes; None when this system does not say."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _size(b: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if b < 1024 or unit == "PiB":
            return f"{b:.1f} {unit}" if unit != "B" else f"{b:.0f} B"
        b /= 1024
    return f"{b:.1f} PiB"


def check_fits(cfg: RunConfig, source: str = "config", available: int | None = None) -> int:
    """ConfigError (one line: the estimate and what is available) if a run of ``cfg`` cannot fit in
    memory; else the estimate in bytes."""
    need, what = memory_estimate(cfg)
    have = available_memory() if available is None else available
    if have is not None and need > have:
        raise ConfigError(
            f"{source}: swarm.positions_m: {cfg.n_agents:,} agents on the {cfg.engine} engine need about "
            f"{_size(need)} ({what}); this machine has {_size(have)} available"
        )
    return need
