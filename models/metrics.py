"""Swarm measures: J_n, r_n, links, connectivity, centroid, closest pair.

numpy for the measures, networkx for the graph ones of a neighbour matrix (``graph_measures``:
connected components, algebraic connectivity); the recorder's samples (``graph_measures_edges``)
count the components themselves (``count_components``) and take the Laplacian's eigenvalues without
networkx, the same bits (networkx is imported only when its functions are called). No I/O, no
clock, no state.

J_n and r_n (paper eqs. 22-23) are computed as the published values were:
the mean of phi_ij and of r_ij over neighbour pairs (sum over neighbour pairs
divided by their number). The literal printed denominator 2 n |N_i| is
available as ``jn_rn_literal``; it does NOT reproduce the published numbers
(for a full 7-agent hexagon it gives exactly half the mean).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # annotations only: networkx is imported when its functions are called
    import networkx as nx

__all__ = ["jn_rn", "jn_rn_literal", "link_graph", "graph_measures", "graph_measures_edges", "count_components",
           "algebraic_connectivity", "centroid", "min_pair_distance"]


def _upper(mask: np.ndarray) -> np.ndarray:
    return np.triu(np.asarray(mask, dtype=bool), k=1)


def jn_rn(phi, r, neighbor) -> tuple[float, float]:
    """(J_n, r_n): means of phi and r over unordered neighbour pairs; NaN if none.

    phi, r, neighbor: (n, n) symmetric arrays.
    """
    u = _upper(neighbor)
    if not u.any():
        return float("nan"), float("nan")
    return float(np.asarray(phi)[u].mean()), float(np.asarray(r)[u].mean())


def jn_rn_literal(phi, r, neighbor) -> tuple[float, float]:
    """Eqs. (22)-(23) as printed: sum_i sum_{j in N_i} x_ij / (2 n |N_i|).

    |N_i| is taken per agent; agents with no neighbour contribute 0. Kept to
    document that it does not match the published J_n = 0.9720.
    """
    nb = np.asarray(neighbor, dtype=bool)
    n = nb.shape[0]
    deg = nb.sum(1)
    safe = np.where(deg > 0, deg, 1)
    jn = float((np.where(nb, phi, 0.0).sum(1) / (2 * n * safe)).sum())
    rn = float((np.where(nb, r, 0.0).sum(1) / (2 * n * safe)).sum())
    return jn, rn


#: edge lists up to this long have their components counted by a union-find in Python (for a
#: seven-agent swarm's 10-20 links, 10 us against 500 us for scipy's sparse-matrix routines,
#: whose set-up dominates); longer ones by scipy (faster per edge)
UNION_FIND_MAX_EDGES = 2000


def count_components(n: int, i, j) -> int:
    """The number of connected components of the graph of n nodes with edges (i[k], j[k])."""
    if len(i) <= UNION_FIND_MAX_EDGES:
        parent = list(range(n))

        def root(x: int) -> int:
            while parent[x] != x:
                parent[x] = x = parent[parent[x]]  # path halving
            return x

        count = n
        for a, b in zip(np.asarray(i).tolist(), np.asarray(j).tolist()):
            ra, rb = root(a), root(b)
            if ra != rb:
                parent[ra] = rb
                count -= 1
        return count
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    m = coo_matrix((np.ones(len(i), dtype=np.int8), (i, j)), shape=(n, n))
    return int(connected_components(m, directed=False)[0])


def graph_measures_edges(n: int, i, j, algebraic: bool = True) -> tuple[int, int, float]:
    """``graph_measures`` from an edge list (i[k] < j[k], distinct pairs) of n agents.

    The components are counted here (``count_components``: a count, the same as networkx's,
    at a fraction of the cost; the recorder takes one per sample); the algebraic connectivity
    comes from the Laplacian built here, the matrix ``networkx.laplacian_spectrum`` builds,
    through the same LAPACK call: the same bits (tests/unit/models/test_metrics.py), without
    networkx's graph and its sparse conversions."""
    i, j = np.asarray(i, dtype=np.int64), np.asarray(j, dtype=np.int64)
    n_comp = count_components(n, i, j)
    if not algebraic:
        return len(i), n_comp, float("nan")
    if n < 2 or n_comp > 1:
        return len(i), n_comp, 0.0
    return len(i), n_comp, algebraic_connectivity(n, i, j)


def algebraic_connectivity(n: int, i: np.ndarray, j: np.ndarray) -> float:
    """The second-smallest eigenvalue of the Laplacian of the graph with edges (i[k], j[k])
    (distinct pairs, i < j) over n nodes: degree on the diagonal, -1 per edge, as
    ``networkx.laplacian_matrix`` makes it, and scipy's ``eigvalsh`` as
    ``networkx.laplacian_spectrum`` calls it."""
    from scipy.linalg import eigvalsh

    lap = np.zeros((n, n))
    lap[i, j] = lap[j, i] = -1.0
    lap[np.arange(n), np.arange(n)] = np.bincount(np.concatenate([i, j]), minlength=n)
    return float(np.sort(eigvalsh(lap))[1])


def link_graph(neighbor) -> nx.Graph:
    """Undirected networkx graph of the agents with an edge per neighbour pair."""
    import networkx as nx

    nb = np.asarray(neighbor, dtype=bool)
    g = nx.Graph()
    g.add_nodes_from(range(nb.shape[0]))
    i, j = np.nonzero(_upper(nb))
    g.add_edges_from(zip(i.tolist(), j.tolist()))
    return g


def graph_measures(neighbor, algebraic: bool = True) -> tuple[int, int, float]:
    """(n_links, n_components, algebraic connectivity) of the link graph.

    Algebraic connectivity is the second-smallest Laplacian eigenvalue
    (0 for a disconnected graph or a single agent; NaN when not asked for,
    since the dense eigenproblem costs O(n^3)).
    """
    return _measures(link_graph(neighbor), algebraic)


def _measures(g: nx.Graph, algebraic: bool) -> tuple[int, int, float]:
    import networkx as nx

    n_comp = nx.number_connected_components(g)
    if not algebraic:
        ac = float("nan")
    elif g.number_of_nodes() < 2 or n_comp > 1:
        ac = 0.0
    else:
        ac = float(np.sort(nx.laplacian_spectrum(g))[1])
    return g.number_of_edges(), n_comp, ac


def centroid(q) -> np.ndarray:
    """Mean position (2,) in metres."""
    return np.asarray(q, dtype=float).mean(axis=0)


def min_pair_distance(q) -> float:
    """Smallest distance between two agents in metres (NaN for one agent)."""
    q = np.asarray(q, dtype=float)
    if len(q) < 2:
        return float("nan")
    d = np.hypot(q[:, None, 0] - q[None, :, 0], q[:, None, 1] - q[None, :, 1])
    if q.shape[1] > 2:  # (n, 3): with altitudes
        d = np.hypot(d, q[:, None, 2] - q[None, :, 2])
    return float(d[_upper(np.ones_like(d, dtype=bool))].min())
