"""Warnings of suspicious but legal set-ups: what cosim says about a config beyond accepting it
(agents that start jammed or on one point, a destination out of reach in time, an entry timeout
shorter than a beacon period, keys that the chosen channel or engine ignores)."""

from __future__ import annotations

import numpy as np

from cosim.config.run import RunConfig

__all__ = ["config_warnings", "coincident_pairs", "stability_margin"]


def _listed(idx: np.ndarray, shown: int = 5) -> str:
    head = ", ".join(str(int(i)) for i in idx[:shown])
    return head + (f", ... ({len(idx) - shown} more)" if len(idx) > shown else "")


def coincident_pairs(q: np.ndarray) -> tuple[int, tuple[int, int] | None]:
    """How many pairs of rows of ``q`` are the same point, and the first such pair (i < j, in
    row-major order); O(n log n) by sorting, so 100,000 agents take milliseconds."""
    if len(q) < 2:
        return 0, None
    # + 0.0 makes -0.0 into 0.0: np.unique(axis=0) compares rows by their bytes
    _, inverse, counts = np.unique(np.asarray(q, float) + 0.0, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    total = int((counts * (counts - 1) // 2).sum())
    if total == 0:
        return 0, None
    rows = np.nonzero(counts[inverse] > 1)[0]  # rows that share their point with another
    i = int(rows[0])  # the smallest such row; its twins all come after it
    j = int(rows[(inverse[rows] == inverse[i]) & (rows > i)][0])
    return total, (i, j)


def config_warnings(cfg: RunConfig, given=()) -> list[str]:
    """Suspicious but legal set-ups, one line each (not errors); many of a kind are summarised in one
    line. Every check is vectorised: 100,000 agents are checked in well under a second. ``given``:
    the dotted keys the user set on purpose (--set, overrides): a run shortened by
    ``time.duration_s`` is not told that it cannot arrive (run.json keeps every warning)."""
    q = np.asarray(cfg.swarm.positions_m, dtype=float)
    return [*_start_warnings(cfg, q), *_timing_warnings(cfg, q, set(given)), *_ignored_key_warnings(cfg),
            *_stability_warnings(cfg)]


#: warn when h x lam reaches this: three quarters of explicit Euler's bound of 2
STABILITY_WARN = 1.5


def _stability_warnings(cfg: RunConfig) -> list[str]:
    """The point model's explicit Euler step near its stability bound (h k m -> 2)."""
    if cfg.vehicle.model != "point" or cfg.mobility.model != "controller":
        return []
    margin = stability_margin(cfg)
    if margin is None or margin[0] < STABILITY_WARN:
        return []
    hl, h, lam, m = margin
    return [f"time.control_period_s: the point model moves by explicit Euler steps; h x the largest eigenvalue "
            f"of the gradient's linearisation at the start (up to {m} neighbours an agent) = {h:g} s x {lam:.3g} /s "
            f"= {hl:.2f}, near or past the stability bound of 2 (and a swarm that contracts stiffens), so it may "
            f"oscillate or fling agents, a result of the step and not of the swarm; use a control period below "
            f"{1.0 / lam:.3g} s, or a vehicle model (vehicle.model = \"multirotor\"); docs/model.md"]


def _start_warnings(cfg: RunConfig, q: np.ndarray) -> list[str]:
    """Agents that start inside a jamming area that is on, or on one point with another."""
    out = []
    for k, a in enumerate(cfg.jamming.areas):
        if a.active_s is not None and not (a.active_s[0] <= 0.0 < a.active_s[1]):
            continue
        over = a.shape().contains(q)
        if a.z_range_m is not None:  # a prism: at the agents' start altitudes
            z = cfg.swarm.altitudes()
            over &= (z >= a.z_range_m[0]) & (z <= a.z_range_m[1])
        inside = np.nonzero(over)[0]
        if len(inside) == 1:
            i = int(inside[0])
            out.append(f"swarm.positions_m[{i}]: agent {i} starts inside jamming.areas[{k}]; it has no link "
                       "from the start")
        elif len(inside) > 1:
            out.append(f"swarm.positions_m: {len(inside)} agents start inside jamming.areas[{k}] (agents "
                       f"{_listed(inside)}); they have no link from the start")
    total, first = coincident_pairs(q)
    if total == 1:
        out.append(f"swarm.positions_m[{first[1]}]: agents {first[0]} and {first[1]} start at the same point")
    elif total > 1:
        out.append(f"swarm.positions_m: {total:,} pairs of agents start at the same point (first: "
                   f"{first[0]}-{first[1]})")
    return out


def _timing_warnings(cfg: RunConfig, q: np.ndarray, given: set = frozenset()) -> list[str]:
    """A destination out of reach in the run's time; a table entry that one late beacon empties; a prr
    prior that never admits a link."""
    out = []
    mv = cfg.controller.movement
    speed = mv.destination_speed_mps * cfg.movement_repeat
    moving_s = max(0.0, cfg.time.duration_s - mv.start_s)
    dist = float(np.hypot(*(q.mean(axis=0) - np.asarray(cfg.destination.position_m))))
    if dist > speed * moving_s + cfg.destination.square_side_m / 2 and "time.duration_s" not in given:
        out.append(f"controller.movement.destination_speed_mps: the destination is {dist:.1f} m from the swarm's "
                   f"centroid, but at {speed:g} m/s for {moving_s:g} s the swarm covers at most "
                   f"{speed * moving_s:.1f} m; it cannot arrive before time.duration_s")
    if cfg.engine == "des" and cfg.receiver.entry_timeout_s < 1.5 * cfg.beacon.period_s * (1 - 1e-9):
        out.append(f"receiver.entry_timeout_s: {cfg.receiver.entry_timeout_s:g} s is shorter than 1.5 x "
                   f"beacon.period_s ({cfg.beacon.period_s:g} s): one late or lost beacon empties a table entry, and "
                   f"agents are lost for that alone; use at least {1.5 * cfg.beacon.period_s:g} s")
    md = cfg.medium
    off = md.phy_mismatches() if md.channel == "sinr" and cfg.engine == "des" else []
    if off:
        out.append(f"medium.phy = \"{md.phy}\", but {'; '.join(off)}: the set no longer matches a real PHY "
                   "(say medium.phy = \"none\" if that is meant)")
    rx = cfg.receiver
    if cfg.engine == "des" and rx.quality == "prr":
        a, b = rx.prr_prior
        best = (rx.prr_window + a) / (rx.prr_window + a + b)
        if best < cfg.channel.reception_threshold:
            out.append(f"receiver.prr_prior: a link that delivers every beacon measures at most "
                       f"({rx.prr_window} + {a:g}) / ({rx.prr_window} + {a:g} + {b:g}) = {best:.3f}, below P_T = "
                       f"{cfg.channel.reception_threshold:g}: no link is ever admitted; widen receiver.prr_window "
                       "or lower the prior")
    return out


def _ignored_key_warnings(cfg: RunConfig) -> list[str]:
    """Keys the chosen channel, engine or behaviour does not use."""
    out = []
    md = cfg.medium
    radio_keys = sorted({"sinr", "mac", "csma", "queue_packets"} & md.model_fields_set)
    if radio_keys and (md.channel != "sinr" or cfg.engine != "des"):
        where = f'medium.channel = "{md.channel}"' if md.channel != "sinr" else 'engine = "lockstep"'
        out.append(f"medium.{radio_keys[0]}: set, but only the des engine's sinr channel uses it ({where}); "
                   f"ignored: {', '.join('medium.' + k for k in radio_keys)}")
    if cfg.jammers and cfg.engine != "des":
        out.append(f"jammers: {len(cfg.jammers)} jammer(s) that emit power, but the lockstep engine has no radio: "
                   "ignored (only jamming.areas act on lockstep)")
    floor = md.sinr.noise_dbm - md.sinr.interference_floor_db
    if md.channel == "sinr" and cfg.engine == "des" and md.sinr.sensitivity_dbm < floor:
        out.append(f"medium.sinr.sensitivity_dbm: {md.sinr.sensitivity_dbm:g} dBm is below the interference floor "
                   f"({floor:.1f} dBm): receivers beyond the floor's reach are not evaluated, so packets they "
                   "could decode are never logged")
    ctl = cfg.controller
    if ctl.behaviour_options:
        from cosim.behaviour import BUILTIN

        if ctl.behaviour in BUILTIN:
            out.append(f'controller.behaviour_options: set, but the built-in "{ctl.behaviour}" behaviour takes no '
                       f"options (they are for your own behaviour); ignored: "
                       f"{', '.join(sorted(ctl.behaviour_options))}")
    return out


def stability_margin(cfg) -> tuple[float, float, float, int] | None:
    """For the point model's explicit Euler step: (h x lam, h, lam, neighbours), lam the largest
    eigenvalue of the gradient's linearisation at the start positions (the Laplacian of the links
    within R weighted by the per-pair stiffness |dG/dr|, 1/s; up to 2000 agents exactly, beyond by
    Gershgorin's bound, twice the largest weighted degree) and ``neighbours`` the most any agent
    has. Explicit Euler is stable for h lam < 2; None with no pair within R."""
    from scipy.spatial import cKDTree

    from cosim.models.channel import communication_range, rho_printed

    p = cfg.channel.params()
    q = np.asarray(cfg.swarm.positions_m, float)
    if len(q) < 2:
        return None
    R = communication_range(p)
    tree = cKDTree(q)
    # a bounded amount of work whatever the swarm: the links of at most 2000 agents (evenly spread
    # over the rows; beyond, lam is Gershgorin's bound over those agents), skipped when even those
    # hold more than 2 million links (a config that size is refused for its memory anyway)
    rows = np.arange(len(q)) if len(q) <= 2000 else np.linspace(0, len(q) - 1, 2000).astype(np.int64)
    if int(tree.query_ball_point(q[rows], R, return_length=True).sum()) > 2_000_000:
        return None
    if len(q) <= 2000:
        pairs = tree.query_pairs(R, output_type="ndarray")
    else:
        near = tree.query_ball_point(q[rows], R)
        a = np.repeat(rows, [len(x) for x in near])
        b = np.concatenate([np.asarray(x, np.int64) for x in near])
        pairs = np.stack([a, b], -1)[a != b]
    if not len(pairs):
        return None
    i, j = pairs[:, 0], pairs[:, 1]
    r = np.hypot(*(q[i] - q[j]).T)
    gain = cfg.controller.gradient.gain
    unit = cfg.controller.gradient.direction == "unit"

    def force(x):  # the gradient's pull along a link of length x (eq. 13 with eq. 10 as printed)
        return gain * rho_printed(x, p) * (1.0 if unit else x / np.sqrt(1.0 + x))

    e = 1e-4 * np.maximum(r, 1.0)
    k = np.abs(force(r + e) - force(r - e)) / (2 * e)
    n = len(q)
    if n > 2000:  # each sampled agent's links once (a, b): its weighted degree is the sum over them
        deg = np.bincount(i, k, n)
        lam = 2.0 * float(deg.max())
        count = int(np.bincount(i, minlength=n).max())
        h = cfg.time.control_period_s
        return h * lam, h, lam, count
    deg = np.bincount(i, k, n) + np.bincount(j, k, n)
    if n <= 500:  # an eigenproblem of n x n: milliseconds up to 500, seconds at 2000
        lap = np.diag(deg)
        lap[i, j] -= k
        lap[j, i] -= k
        lam = float(np.linalg.eigvalsh(lap)[-1])
    else:
        lam = 2.0 * float(deg.max())
    count = int((np.bincount(i, minlength=n) + np.bincount(j, minlength=n)).max())
    h = cfg.time.control_period_s
    return h * lam, h, lam, count
