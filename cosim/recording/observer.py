"""The truth of a sample, as an observer outside the swarm sees it: each agent's true neighbours
(a(r) >= P_T after jamming), J_n and r_n over them, the literal eq. (22)/(23), the link graph's
components and algebraic connectivity, the centroid and the closest pair. Computed from the true
positions with ``cosim.models``; never shown to an agent (the recorder writes it)."""

from __future__ import annotations

import numpy as np

from cosim.models.channel import communication_range
from cosim.models.links import pair_links
from cosim.models.metrics import centroid, graph_measures_edges, jn_rn_literal

__all__ = ["Observer"]


class Observer:
    """The true measures of samples of one scenario (its channel, areas and their factors)."""

    def __init__(self, scenario, algebraic: bool = True):
        self.sc = scenario
        self.algebraic = algebraic

    def neighbour_pairs(self, q: np.ndarray, t: float, z: np.ndarray | None = None):
        """Pairs i < j within the range R (row-major order), with phi, r and the neighbour flag.

        Only pairs with a(r) >= P_T can be neighbours, so a k-d tree finds them instead
        of testing all n^2; the per-pair arithmetic and the order of the pairs are those
        of the dense ``cosim.models.links.link_state`` (so the means come out bit for bit).
        """
        from scipy.spatial import cKDTree

        p = self.sc.channel
        rng = communication_range(p) * (1 + 1e-9)
        pts = q if z is None else np.column_stack([q, z])  # 3-D distances when the altitudes matter
        pairs = cKDTree(pts).query_pairs(rng, output_type="ndarray") if len(q) > 1 else np.zeros((0, 2), int)
        if len(pairs):
            pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
        pi, pj = pairs[:, 0], pairs[:, 1]
        r, _, _, _, phi, nb = pair_links(q, pi, pj, p, self.sc.areas_at(t), self.sc.a_factor, self.sc.g_factor, z)
        return pi, pj, phi, r, nb

    def measure(self, t: float, q, v, isolated, fs, known_jams, perceived=None, energy=None, z=None,
                vz=None, z_matters: bool = False) -> tuple[dict, dict]:
        """(agents columns, metrics row) of one sample at time t: positions q (n, 2), velocities v,
        flags, f1/f2/f3 (3, n), altitudes z and vertical speeds vz (n,; None: 0); ``z_matters``:
        the distances and the areas' tests take the altitudes (else every distance is 2-D).

        ``perceived`` (des) is a dict with per-agent ``n_table`` and the swarm's
        ``J_n_perceived``, ``r_n_perceived``, ``n_table_entries``,
        ``mean_entry_age_s``; without it (lockstep, oracle knowledge) the
        perceived measures are the true ones.
        """
        n = len(q)
        zd = z if z_matters else None
        pi, pj, phi, r, nb = self.neighbour_pairs(q, t, zd)
        n_nb = (np.bincount(pi[nb], minlength=n) + np.bincount(pj[nb], minlength=n)).astype(np.int32)
        jn = float(phi[nb].mean()) if nb.any() else float("nan")
        rn = float(r[nb].mean()) if nb.any() else float("nan")
        if perceived is None:
            perceived = dict(n_table=n_nb, J_n_perceived=jn, r_n_perceived=rn,
                             n_table_entries=int(n_nb.sum()), mean_entry_age_s=0.0)
        agents_cols = dict(
            t_s=np.full(n, t), agent=np.arange(n).astype(np.int32), x_m=q[:, 0].copy(), y_m=q[:, 1].copy(),
            vx_mps=v[:, 0].copy(), vy_mps=v[:, 1].copy(), n_neighbors=n_nb,
            isolated=np.asarray(isolated, bool).copy(), f1=fs[0].copy(), f2=fs[1].copy(), f3=fs[2].copy(),
            known_jams=np.asarray(known_jams, dtype=np.int32),
            n_table=np.asarray(perceived["n_table"], dtype=np.int32),
            energy_j=np.full(n, np.nan) if energy is None else np.asarray(energy, float).copy(),  # NaN: null
            z_m=np.zeros(n) if z is None else np.asarray(z, float).copy(),
            vz_mps=np.zeros(n) if vz is None else np.asarray(vz, float).copy(),
        )
        jl, rl = _literal(n, pi[nb], pj[nb], phi[nb], r[nb])
        n_links, n_comp, ac = graph_measures_edges(n, pi[nb], pj[nb], self.algebraic)
        c = centroid(q)
        row = dict(
            t_s=t, J_n=jn, r_n=rn, J_n_literal=jl, r_n_literal=rl, n_links=n_links, n_components=n_comp,
            algebraic_connectivity=ac, centroid_x_m=float(c[0]), centroid_y_m=float(c[1]),
            min_pair_distance_m=_closest_pair(q if zd is None else np.column_stack([q, zd])),
            J_n_perceived=float(perceived["J_n_perceived"]), r_n_perceived=float(perceived["r_n_perceived"]),
            n_table_entries=int(perceived["n_table_entries"]), mean_entry_age_s=float(perceived["mean_entry_age_s"]),
            known_jams_mean=float(np.mean(known_jams)),
        )
        return agents_cols, row


def _literal(n: int, i, j, phi, r) -> tuple[float, float]:
    """Eq. (22)/(23) with the printed 2 n |N_i| denominator, from the neighbour pairs.

    Up to 300 agents through the dense ``cosim.models.metrics.jn_rn_literal`` (bit for bit what it
    gives); beyond, the same sum taken pair by pair (equal up to rounding), to stay O(pairs).
    """
    if n > 300:
        deg = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
        w = 1.0 / (2 * n * np.maximum(deg, 1))
        return float((phi * (w[i] + w[j])).sum()), float((r * (w[i] + w[j])).sum())
    nb = np.zeros((n, n), dtype=bool)
    P = np.zeros((n, n))
    R = np.zeros((n, n))
    nb[i, j] = nb[j, i] = True
    P[i, j] = P[j, i] = phi
    R[i, j] = R[j, i] = r
    return jn_rn_literal(P, R, nb)


def _closest_pair(q: np.ndarray) -> float:
    """Smallest inter-agent distance, np.hypot of the closest pair found by a k-d tree."""
    if len(q) < 2:
        return float("nan")
    from scipy.spatial import cKDTree

    _, k = cKDTree(q).query(q, k=2)
    other = k[:, 1]
    d = np.hypot(q[:, 0] - q[other, 0], q[:, 1] - q[other, 1])
    if q.shape[1] > 2:  # with altitudes
        d = np.hypot(d, q[:, 2] - q[other, 2])
    return float(d.min())
