"""A figure cosim lays out is drawn once when it is saved, into the same pixels as before."""

import matplotlib.figure

from cosim.analysis import plotting
from cosim.analysis.plotting import save, subplots


def _figure():
    fig, ax = subplots(1, 2, figsize=(6, 3))
    for a in ax:
        a.plot([0, 1, 2], [2, 0, 1], label="a long label to lay out")
        a.set_xlabel("t (s)")
        a.legend()
    fig.suptitle("a title")
    return fig


def test_a_saved_figure_is_drawn_once_and_gives_the_pixels_of_tight_layout_then_savefig(tmp_path, monkeypatch):
    draws = []
    plain = matplotlib.figure.Figure.draw
    monkeypatch.setattr(matplotlib.figure.Figure, "draw", lambda self, r: (draws.append(1), plain(self, r))[1])
    save(_figure(), tmp_path / "ours.png")
    assert len(draws) == 1  # tight_layout measures without a draw; savefig renders once
    draws.clear()
    fig = _figure()  # the plain way: tight_layout, then savefig (which draws it twice)
    fig.tight_layout()
    fig.savefig(tmp_path / "plain.png", dpi=plotting._OPTS["dpi"])  # (the resolution save writes at)
    assert len(draws) == 2
    assert (tmp_path / "ours.png").read_bytes() == (tmp_path / "plain.png").read_bytes()
