"""The figure functions in a notebook: a Figure back without a file, the user's own axes or figure
drawn into, run.plot() shown as images, a run shown as a table."""

from __future__ import annotations

import matplotlib.pyplot as plt
import pytest

from cosim.analysis.figures import plot_connectivity, plot_metrics, plot_trajectories
from cosim.analysis.radio import plot_delivery_by_cause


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
