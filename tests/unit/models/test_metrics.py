"""J_n and r_n over neighbour pairs, the literal eq. (22), graph measures."""

import numpy as np
import pytest

from cosim.models.channel import ChannelParams
from cosim.models.links import link_state
from cosim.models.metrics import graph_measures, graph_measures_edges, jn_rn, jn_rn_literal, min_pair_distance

P = ChannelParams()


def hexagon(d):
    ang = np.radians(np.arange(6) * 60)
    return np.vstack([[0, 0], np.c_[d * np.cos(ang), d * np.sin(ang)]])


def test_hexagon_means_and_literal_half():
    q = hexagon(20.0)
    ls = link_state(q, q, np.arange(7), P)
    jn, rn = jn_rn(ls.phi, ls.r_m, ls.neighbor)
    # 21 pairs: 12 at d, 6 at sqrt(3) d, 3 at 2 d, all within range
    assert ls.neighbor.sum() == 42
    assert rn == pytest.approx(20 * (12 + 6 * np.sqrt(3) + 6) / 21)
    jl, rl = jn_rn_literal(ls.phi, ls.r_m, ls.neighbor)
    assert jl == pytest.approx(jn / 2) and rl == pytest.approx(rn / 2)


def test_no_neighbours_gives_nan():
    q = np.array([[0.0, 0], [500.0, 0]])
    ls = link_state(q, q, np.arange(2), P)
    jn, rn = jn_rn(ls.phi, ls.r_m, ls.neighbor)
    assert np.isnan(jn) and np.isnan(rn)
    assert graph_measures(ls.neighbor) == (0, 2, 0.0)


def test_graph_measures_path_and_complete():
    q = np.array([[0.0, 0], [30, 0], [60, 0]])  # 0-2 at 60 m is a neighbour too (a >= P_T)
    ls = link_state(q, q, np.arange(3), P)
    assert graph_measures(ls.neighbor) == (3, 1, pytest.approx(3.0))
    q = np.array([[0.0, 0], [40, 0], [80, 0]])  # a path: 0-2 at 80 m is out of range
    ls = link_state(q, q, np.arange(3), P)
    n_links, n_comp, ac = graph_measures(ls.neighbor)
    assert (n_links, n_comp) == (2, 1) and ac == pytest.approx(1.0)


def test_min_pair_distance():
    assert min_pair_distance(np.array([[0, 0], [3, 4], [10, 0]])) == 5.0
    assert np.isnan(min_pair_distance(np.zeros((1, 2))))


def test_jammed_links_are_never_neighbours():
    from cosim.models.geometry import Rect

    q = np.array([[0.0, 0], [30, 0]])
    ls = link_state(q, q, np.arange(2), P, [Rect(10, -1, 12, 1)])
    assert ls.jammed[0, 1] and not ls.neighbor[0, 1]
    assert ls.a[0, 1] <= 0.5
    assert ls.phi[0, 1] == pytest.approx(0.25 * ls.a[0, 1] / 0.5 * ls.g[0, 1] / 0.5)


@pytest.mark.parametrize("seed", range(5))
def test_components_without_the_spectrum_match_networkx(seed):
    import networkx as nx

    from cosim.models.metrics import graph_measures_edges

    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 300))
    pairs = {tuple(sorted(p)) for p in rng.integers(0, n, (int(rng.integers(0, 2 * n)), 2)) if p[0] != p[1]}
    i = np.array([p[0] for p in sorted(pairs)], dtype=np.int64)
    j = np.array([p[1] for p in sorted(pairs)], dtype=np.int64)
    g = nx.Graph()
    g.add_nodes_from(range(n))
    g.add_edges_from(pairs)
    links, comps, ac = graph_measures_edges(n, i, j, algebraic=False)
    assert (links, comps) == (g.number_of_edges(), nx.number_connected_components(g)) and np.isnan(ac)
    assert graph_measures_edges(n, i, j, algebraic=True)[:2] == (links, comps)


@pytest.mark.parametrize("limit", [0, 10**9])  # scipy's routines for every list, or the union-find
def test_components_counted_either_way_are_networkxs(limit, monkeypatch):
    import networkx as nx

    import cosim.models.metrics as metrics

    monkeypatch.setattr(metrics, "UNION_FIND_MAX_EDGES", limit)
    rng = np.random.default_rng(11)
    counts = set()
    for n in [1, 2, 3, *rng.integers(4, 400, 60).tolist()]:
        k = int(rng.integers(0, 2 * n))  # sparse to dense enough to join everything
        pairs = {tuple(sorted(p)) for p in rng.integers(0, n, (k, 2)).tolist() if p[0] != p[1]}
        g = nx.Graph()
        g.add_nodes_from(range(n))
        g.add_edges_from(pairs)
        i, j = np.array(sorted(pairs), dtype=np.int64).reshape(-1, 2).T
        got = metrics.count_components(n, i, j)
        assert got == nx.number_connected_components(g), (n, len(pairs))
        counts.add(min(got, 3))
    assert counts == {1, 2, 3}  # connected, split in two, and in many pieces all came up


def test_sample_graph_measures_from_edges_are_networkxs_bit_for_bit():
    """The recorder's measures from an edge list (its own Laplacian, scipy's eigvalsh) against
    networkx's from the neighbour matrix (laplacian_spectrum): the same links, components and
    algebraic connectivity, to the last bit, for empty, tiny, sparse, dense, disconnected graphs."""
    rng = np.random.default_rng(7)
    seen = {"connected": 0, "disconnected": 0}
    for n in [0, 1, 2, 3, *rng.integers(4, 80, 120).tolist()]:
        nb = np.triu(rng.random((n, n)) < rng.uniform(0.0, 0.5) ** 2, 1)
        nb = nb | nb.T
        i, j = np.nonzero(np.triu(nb, 1))
        ref = graph_measures(nb)
        got = graph_measures_edges(n, i, j)
        assert got[:2] == ref[:2] and np.float64(got[2]).tobytes() == np.float64(ref[2]).tobytes(), (n, got, ref)
        assert graph_measures_edges(n, i, j, algebraic=False)[:2] == ref[:2]
        if ref[1] > 1:
            seen["disconnected"] += 1
        elif n > 1:
            seen["connected"] += 1
    assert seen["connected"] > 20 and seen["disconnected"] > 20
