"""Run.graph: who hears whom, checked against what the test computes itself (distances and the
paper's range, the packet log) and against what the engine recorded (its tables' sizes)."""

from __future__ import annotations

import networkx as nx
import pytest
from scipy.spatial.distance import pdist, squareform

from cosim.models.channel import communication_range


@pytest.fixture(scope="module")
def run(paper_run):
    return paper_run("fig6_cosim", "time.duration_s=60")


def test_true_graph_is_every_pair_in_range_away_from_the_jamming(run):
    from cosim.analysis.metrics import channel_params

    r_c = communication_range(channel_params(run.config))
    a = run.agents[run.agents.t_s == 0.0].sort_values("agent")
    d = squareform(pdist(a[["x_m", "y_m"]].to_numpy()))
    expect = {(i, j) for i in range(len(a)) for j in range(i + 1, len(a)) if d[i, j] <= r_c}
    g = run.graph(0.0)
    assert isinstance(g, nx.Graph) and not g.is_directed() and g.number_of_nodes() == len(a)
    assert {tuple(sorted(e)) for e in g.edges} == expect and len(expect) > 0
    for i, j, e in g.edges(data=True):
        assert e["distance_m"] == pytest.approx(d[i, j]) and 0 < e["quality"] <= 1
    # and at every sample, the links the recorder counted (metrics.parquet n_links, jamming included)
    m = run.metrics.set_index("t_s")
    for t in (10.0, 30.0, 45.5, 59.0):
        gt = run.graph(t)
        assert gt.number_of_edges() == m.n_links.loc[gt.graph["t_s"]]


def test_perceived_graph_is_the_admitted_beacons_within_the_timeout_and_matches_the_tables(run):
    timeout = run.config["receiver"]["entry_timeout_s"]
    pk = run.packets
    for t in (10.0, 30.0, 59.0):
        g = run.graph(t, "perceived")
        assert g.is_directed()
        w = pk[pk.admitted & (pk.kind == "beacon") & (pk.t_rx_s <= t) & (pk.t_rx_s > t - timeout)]
        assert set(g.edges) == set(zip(w.dst.astype(int), w.src.astype(int)))
        # the engine's own neighbour tables at that sample had exactly these entries
        a = run.agents[run.agents.t_s == t].sort_values("agent")
        assert [g.out_degree(i) for i in a.agent] == a.n_table.tolist()
        ages = [e["age_s"] for *_, e in g.edges(data=True)]
        assert ages and 0 <= min(ages) and max(ages) < timeout
    one = run.graph(30.0, "perceived", agent=2)
    assert all(2 in e for e in one.edges) and one.number_of_edges() == run.graph(30.0, "perceived").degree(2)


def test_graphs_every_and_bad_arguments(run, paper_run):
    series = run.graphs(20.0)
    assert [g.graph["t_s"] for g in series] == [0.0, 20.0, 40.0, 60.0]
    with pytest.raises(ValueError, match="kind"):
        run.graph(1.0, "heard")
    with pytest.raises(ValueError, match="agent = 99"):
        run.graph(1.0, agent=99)
    lockstep = paper_run("fig6", "time.duration_s=5")
    with pytest.raises(ValueError, match="needs a des run"):
        lockstep.graph(1.0, "perceived")
    assert lockstep.graph(1.0).number_of_edges() > 0
