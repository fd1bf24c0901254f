"""The figure functions in a notebook: a Figure back without a file, the user's own axes or figure
drawn into, run.plot() shown as images, a run shown as a table."""

from __future__ import annotations

import matplotlib.pyplot as plt
import pytest

from cosim.analysis.figures import plot_connectivity, plot_metrics, plot_trajectories
from cosim.analysis.radio import plot_delivery_by_cause

ROOT = __import__("pathlib").Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def run(paper_run):
    return paper_run("fig6_cosim", "time.duration_s=30")


def test_without_a_file_the_figure_is_returned_open(run):
    fig, data = plot_metrics(run)
    assert isinstance(fig, plt.Figure) and len(fig.axes) == 2 and len(data)
    assert plt.fignum_exists(fig.number)  # not closed: a notebook shows it
    plt.close(fig)


def test_into_the_users_axes_and_figure(run, tmp_path):
    mine, ax = plt.subplots()
    got, _ = plot_trajectories(run, ax=ax)
    assert got is mine and len(ax.lines) >= run.info["rows"]["agents"] // len(run.agents.t_s.unique())
    other = plt.figure()
    got, _ = plot_connectivity(run, fig=other)
    assert got is other and len(other.axes) >= 2
    with pytest.raises(ValueError, match="pass fig="):
        plot_metrics(run, ax=ax)
    # with a file as well: the user's figure is written and stays open
    f, fax = plt.subplots()
    path, _ = plot_delivery_by_cause(run, tmp_path, ax=fax)
    assert path == tmp_path / "delivery_by_cause.png" and path.is_file() and plt.fignum_exists(f.number)
    for x in (mine, other, f):
        plt.close(x)


@pytest.mark.slow
def test_run_plot_and_the_run_show_in_a_notebook(run, tmp_path):
    import shutil

    from cosim.analysis.load import load_run

    d = tmp_path / "r"
    shutil.copytree(run.path, d)
    r = load_run(d, tables=())
    made = r.plot()
    html = made._repr_html_()
    assert html.count("data:image/png;base64,") == sum(1 for p in made.values() if str(p).endswith(".png")) >= 4
    table = r._repr_html_()
    assert "cosim run" in table and "des, " in table and "agents.parquet" in table and "<script" not in table


@pytest.mark.slow
def test_figures_say_what_they_show(run, paper_run, tmp_path):
    from cosim.analysis.compare import compare_runs, config_differences
    from cosim.analysis.figures import plot_jam_knowledge

    ls = paper_run("fig6", "time.duration_s=30")
    fig, _ = plot_jam_knowledge(ls)
    assert "lockstep" in fig.axes[0].get_title() and "piggyback" not in fig.axes[0].get_title()
    plt.close(fig)
    fig, _ = plot_connectivity(run)
    links, comps, lam = fig.axes[:3]
    assert comps.get_ylabel() == "components" and links.get_ylabel() == "links"
    perceived = [ln for ln in links.lines if "table entries" in ln.get_label()][0]
    assert perceived.get_ydata()[0] > 0  # from the first beacons on, not the empty start
    plt.close(fig)
    grid = [[25.0 * (k % 5), 25.0 * (k // 5)] for k in range(20)]
    big = paper_run("fig6_cosim", "time.duration_s=5", f"swarm.positions_m={grid}")
    fig, _ = plot_trajectories(big)
    assert len(fig.axes) == 2 and fig.axes[1].get_ylabel() == "agent"  # a colour bar, not 10 of 20 names
    assert not any(t.startswith("agent ") for t in fig.axes[0].get_legend_handles_labels()[1])
    plt.close(fig)
    assert config_differences([{"a": {"b": 1, "c": 2}}, {"a": {"b": 1, "c": 3}}]) == ["a.c"]
    _, png = compare_runs([run.path, ls.path], out=tmp_path / "c.png")
    assert png.is_file()


@pytest.mark.slow
def test_a_signal_while_a_figure_is_written_leaves_the_previous_one(tmp_path, monkeypatch):
    """Figures (and the viewer's page) go to a hidden file and are renamed: a Ctrl-C mid-write
    left the previous good file at 0 bytes before."""
    import matplotlib.figure

    import cosim
    from cosim.analysis.figures import plot_run
    from cosim.analysis.view import render

    run = cosim.run(ROOT / "experiments" / "paper" / "fig6.toml", out=tmp_path / "r",
                    overrides={"time.duration_s": 10}, plot=False)
    made = plot_run(run.path)
    page, _ = render(run.path)
    before = {k: p.read_bytes() for k, p in made.items()}
    page_before = page.read_bytes()

    def half_then_interrupted(self, fname, *a, **k):
        with open(fname, "wb") as f:
            f.write(b"half")
        raise KeyboardInterrupt

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", half_then_interrupted)
    with pytest.raises(KeyboardInterrupt):
        plot_run(run.path)
    assert {k: p.read_bytes() for k, p in made.items()} == before
    assert not list((run.path / "figures").glob(".*.tmp*"))

    def half_page(self, data, *a, **k):
        with open(self, "w") as f:
            f.write("half")
        raise KeyboardInterrupt

    monkeypatch.setattr(type(page), "write_text", half_page)
    with pytest.raises(KeyboardInterrupt):
        render(run.path)
    assert page.read_bytes() == page_before
