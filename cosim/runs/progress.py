"""Progress bars of the Python API (``cosim.run``, ``cosim.sweep``; the CLI's own run bar is
cosim/cli/progress.py): ``tqdm.auto``, a widget in a Jupyter kernel."""

from __future__ import annotations

__all__ = ["in_notebook", "progress_bar"]


def in_notebook() -> bool:
    """Running in a Jupyter kernel (where stderr is not a terminal, but a bar shows)."""
    import sys

    ip = sys.modules.get("IPython")
    shell = ip.get_ipython() if ip is not None and hasattr(ip, "get_ipython") else None
    return shell is not None and type(shell).__name__ == "ZMQInteractiveShell"


def progress_bar(total: float, progress: bool | None, unit: str, desc: str | None = None, delay_s: float = 3.0):
    """A ``tqdm.auto`` bar for the Python API, or None (``progress``: see ``cosim.api.run``)."""
    if progress is False:
        return None
    from tqdm.auto import tqdm

    shown = progress is True or in_notebook()
    fmt = "{l_bar}{bar}| {n:.0f}/{total:.0f} " + unit + " [{elapsed}<{remaining}]"
    return tqdm(total=total, unit=unit, desc=desc, delay=0.0 if progress is True else delay_s,
                disable=False if shown else None, leave=shown, bar_format=fmt)
