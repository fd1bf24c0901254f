"""Will a run fit in this machine's memory? An estimate from the config, checked before anything runs.

The des engine keeps per-link neighbour tables (``cosim.engines.des.tables``) for the links that carried
a beacon: an entry slot of 7 float64 fields, a pending slot of 8, a read counter, two flags and
the link's place in a hash table, about 350 bytes per link with the slack of the arrays'
doubling, plus three per-link integers when ``receiver.quality = "prr"``. The links are counted
as the ordered pairs within the candidate reach at the start positions, twice over for the new
neighbours that motion brings (``DES_LINK_SLACK``). The lockstep engine with
``lockstep.update = "synchronous"`` builds the (n, n) link state of every pair at once (about
10 float64 arrays). Everything else grows with the agents or the links in range, and the
Parquet writers hold at most ``output.row_group_rows`` rows per table. A run whose estimate is
above the memory available is refused with the estimate, instead of failing (or swapping) after
minutes.
"""

from __future__ import annotations

import os

from cosim.config import ConfigError, RunConfig

__all__ = ["memory_estimate", "available_memory", "check_fits", "BASE_BYTES"]

#: the interpreter, numpy, pandas, pyarrow, scipy and simpy imported, and the writers open with
#: the default row groups' buffers
BASE_BYTES = 250 * 2**20
#: a row buffered for a Parquet row group, per table (Arrow or Python data; events are tuples),
#: and the four tables that buffer: row groups larger than the default add this per extra row
ROW_BUFFER_BYTES = 256
DEFAULT_ROW_GROUP_ROWS = 65536
DES_BYTES_PER_LINK = 350  # entry + pending slots, jams_read, two listed flags, key, hash; doubling slack
DES_LINK_SLACK = 2.0  # links ever used over a run / links at the start
LOCKSTEP_SYNC_BYTES_PER_PAIR = 10 * 8


def memory_estimate(cfg: RunConfig) -> tuple[int, str]:
    """(bytes, what dominates) for a run of ``cfg``."""
    n = cfg.n_agents
    pairs = n * n
    if cfg.engine == "des":
        per = DES_BYTES_PER_LINK + getattr(_receiver_class(cfg), "BYTES_PER_LINK", 0)
        start = _start_links(cfg, _candidate_reach_m(cfg))
        links = DES_LINK_SLACK * start
        what = f"the des engine's neighbour tables, {per} bytes per link, {links:,.0f} links"
        need = per * links
    elif cfg.lockstep.update == "synchronous":
        need = LOCKSTEP_SYNC_BYTES_PER_PAIR * pairs
        what = f"the synchronous lockstep's link state, {LOCKSTEP_SYNC_BYTES_PER_PAIR} bytes per pair of agents"
    else:
        need = 0
        what = "the interpreter and the libraries"
    # the sinr channel's candidate reach is its interference reach: the same links
    extra = _sinr_bytes(cfg, start) if cfg.engine == "des" and _channel(cfg).shared else 0
    rows = max(0, cfg.output.row_group_rows - DEFAULT_ROW_GROUP_ROWS)  # the default's are in BASE_BYTES
    buffers = 4 * ROW_BUFFER_BYTES * rows
    if buffers > need:
        what = f"the Parquet writers' buffers of {cfg.output.row_group_rows:,} rows per row group"
    return int(BASE_BYTES + need + 2000 * n + extra + buffers), what


def _candidate_reach_m(cfg: RunConfig) -> float:
    """How far a beacon can be delivered (the des medium's candidate reach)."""
    return _channel(cfg).reach_m()


def _channel(cfg: RunConfig):
    from cosim.engines.des.radio.channels import make_channel

    return make_channel(cfg.medium, cfg.channel.params())


def _receiver_class(cfg: RunConfig):
    from cosim.engines.des.radio.receivers import receiver_class

    return receiver_class(cfg.receiver)


def _start_links(cfg: RunConfig, reach: float) -> int:
    """Ordered pairs of agents within ``reach`` at the start positions."""
    import numpy as np
    from scipy.spatial import cKDTree

    n = cfg.n_agents
    if n < 2:
        return 0
    tree = cKDTree(np.asarray(cfg.swarm.positions_m, float).reshape(-1, 2))
    return int(tree.count_neighbors(tree, reach)) - n


#: the shared channel: bytes per (transmission, candidate) link held while the transmission is on
#: air or waiting to be resolved (its link arrays and received powers), and how many are held at most
SINR_BYTES_PER_LINK = 200
SINR_HELD_TRANSMISSIONS = 1024


def _sinr_bytes(cfg: RunConfig, links: int | None = None) -> int:
    """The shared channel: per-link shadowing in time (two float64 and a hash entry per link drawn,
    with ``shadowing_decorrelation_m = none``; the field in space holds a few kB), and the
    transmissions held, each with a link per candidate (counted at the start)."""
    from cosim.models.radio import params_from_config, reach_m

    n = cfg.n_agents
    if links is None:
        links = _start_links(cfg, reach_m(params_from_config(cfg.medium.sinr)))
    per_tx = max(links / max(n, 1), 1.0)
    s = cfg.medium.sinr
    shadow = 100 * DES_LINK_SLACK * links if s.shadowing_sigma_db > 0 and s.shadowing_decorrelation_m is None else 0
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
