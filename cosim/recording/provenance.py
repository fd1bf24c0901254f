"""Where a result came from: cosim's version and git commit, the versions of the libraries that
shape the numbers, the interpreter, the platform and numpy's vector instruction sets on this CPU.
Recorded in run.json (``provenance``) and
in every Parquet file's metadata (``cosim.recording.provenance``)."""

from __future__ import annotations

import functools
import platform
import subprocess
from importlib import metadata
from pathlib import Path

__all__ = ["provenance", "LIBRARIES"]

LIBRARIES = ("simpy", "numpy", "scipy", "pandas", "pyarrow", "networkx", "pydantic", "dask", "distributed")


def _git(where: Path) -> tuple[str | None, bool | None]:
    """(commit, whether the work tree differs from it) of the checkout holding ``where``, or
    (None, None) when cosim is not run from a git checkout (an installed wheel)."""
    try:
        top = subprocess.run(["git", "-C", str(where), "rev-parse", "--show-toplevel"], capture_output=True,
                             text=True, timeout=5)
        if top.returncode != 0 or not (Path(top.stdout.strip()) / "cosim").is_dir():
            return None, None
        sha = subprocess.run(["git", "-C", str(where), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=5).stdout.strip() or None
        dirty = subprocess.run(["git", "-C", str(where), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5).stdout.strip() != ""
        return sha, dirty
    except (OSError, subprocess.SubprocessError):
        return None, None


@functools.cache
def provenance() -> dict:
    """The provenance of results made by this process (computed once)."""
    from cosim import __version__

    sha, dirty = _git(Path(__file__).resolve().parent)
    versions = {}
    for lib in LIBRARIES:
        try:
            versions[lib] = metadata.version(lib)
        except metadata.PackageNotFoundError:
            versions[lib] = None
    return {"cosim": __version__, "git_commit": sha, "git_dirty": dirty, "python": platform.python_version(),
            "implementation": platform.python_implementation(), "platform": platform.platform(),
            "machine": platform.machine(), "libraries": versions, "numpy_simd": _numpy_simd()}


def _numpy_simd() -> dict | None:
    """The vector instruction sets numpy was built for (baseline) and uses on this CPU (found):
    its elementwise functions (exp, log, ...) can differ in the last bit between them, so a seed's
    results are bit for bit the same on CPUs with the same sets."""
    import numpy as np

    try:
        simd = np.show_config(mode="dicts").get("SIMD Extensions") or {}
    except Exception:  # an older numpy, or one built without this report
        return None
    return {"baseline": list(simd.get("baseline") or []), "found": list(simd.get("found") or [])}
