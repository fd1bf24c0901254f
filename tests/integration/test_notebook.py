"""docs/notebook.ipynb runs top to bottom in a Jupyter kernel (nbclient, a test extra), from a
folder laid out as the repository is, and shows what it says: the run as a table, the warning,
the comparison, a figure, the sweep's columns, the graph and the trace."""

from __future__ import annotations

import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_the_notebook_runs_and_shows_its_results(tmp_path):
    import nbformat
    from nbclient import NotebookClient

    (tmp_path / "experiments").symlink_to(ROOT / "experiments")
    nb = nbformat.read(ROOT / "docs" / "notebook.ipynb", as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    outs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outs if o.output_type == "error"]
    text = "\n".join(o.get("text", "") + o.get("data", {}).get("text/plain", "") for o in outs)
    html = "\n".join(o.get("data", {}).get("text/html", "") for o in outs)
    assert "<b>cosim run</b>" in html  # the Run as a table
    assert "receiver.entry_timeout_s" in text  # the warning of 1 s beacons with a 0.3 s timeout
    assert "1 s beacons: mean J_n" in text and "0.2 s beacons: mean J_n" in text
    assert any("image/png" in o.get("data", {}) for o in outs)  # a figure, inline
    assert "receiver.entry_timeout_s" in html and "delivery_ratio" in html  # the sweep's summary
    assert "true links" in text and "mobility.ns_movements" in text
    assert (tmp_path / "runs/notebook/fast/export/mobility.ns_movements").is_file()
