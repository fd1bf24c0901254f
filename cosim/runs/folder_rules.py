"""The rules of a run folder, in one place: where a run may go (a new or empty folder, or one
holding a run when overwriting; never a folder being written, a sweep folder, a folder of other
files, or one inside another run or sweep), and the default name runs/<name>/<stamp>-seed<N>.
The CLI, the Python API and the runner all ask here."""

from __future__ import annotations

import time
from pathlib import Path

from cosim.config import RunConfig
from cosim.errors import ConfigError
from cosim.recording.folders import (
    clear_run_folder,
    describe,
    drop_leftovers,
    foreign_files,
    live_writer,
    path_too_long,
    written_by_cosim,
)

__all__ = ["prepare_run_folder", "default_run_dir", "RunFolderProblem"]


class RunFolderProblem(ConfigError):
    """The run folder asked for cannot take this run (it holds other files, another run, or is
    inside a run or sweep folder); the message says which and what to do."""


def default_run_dir(cfg: RunConfig, root: Path = Path("runs")) -> Path:
    """runs/<name>/<YYYYmmdd-HHMMSS>-seed<N>[-k], never an existing folder."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    base = root / cfg.name / f"{stamp}-seed{cfg.seed}"
    path, k = base, 1
    while path.exists():
        k += 1
        path = base.with_name(f"{base.name}-{k}")
    return path


def _ancestor_with(path: Path, name: str) -> Path | None:
    for parent in path.resolve().parents:
        if (parent / name).is_file():
            return parent
    return None


def prepare_run_folder(out: str | Path | None, cfg: RunConfig, overwrite: bool = False) -> tuple[Path, bool]:
    """The run folder for ``cfg`` (``out``, or runs/<name>/<stamp>-seed<N>), checked and made
    writable; returns (path, whether this call made it).

    A run goes only into a new or empty folder, or one holding a run when ``overwrite`` (which
    removes only cosim's files of that run); never into a folder being written, a sweep folder,
    a folder holding other files, or a folder inside another run or sweep.
    """
    path = Path(out) if out is not None else default_run_dir(cfg)
    flag = f"--out {path}"
    too_long = path_too_long(path)
    if too_long:
        raise RunFolderProblem(f"--out {str(path)[:60]}...: {too_long}")
    if path.exists() and not path.is_dir():
        raise RunFolderProblem(f"{flag}: exists and is not a directory")
    for marker, what in (("run.json", "run"), ("sweep.json", "sweep")):
        outer = _ancestor_with(path, marker)
        if outer is not None:
            raise RunFolderProblem(f"{flag}: is inside the {what} folder {outer}; a run folder cannot be inside "
                                   f"another {what}'s folder, choose another --out")
    existed = path.exists()
    if existed:
        w = live_writer(path)
        if w is not None:
            raise RunFolderProblem(f"{flag}: another cosim run is writing there ({describe(w)})")
        if (path / "sweep.json").exists():
            raise RunFolderProblem(f"{flag}: holds a sweep (sweep.json); a run goes into a new or empty folder")
        try:
            drop_leftovers(path)  # of a run refused before it began (a full disk)
        except OSError as exc:
            raise RunFolderProblem(f"{flag}: cannot clear a failed start's files ({exc.strerror or exc})") from None
        if (path / "run.json").exists():
            if not overwrite:
                raise RunFolderProblem(f"{flag}: already holds a run (run.json); pass --overwrite to replace it")
            if not written_by_cosim(path / "run.json"):
                raise RunFolderProblem(f"{flag}: its run.json was not written by cosim; --overwrite removes only a "
                                       "cosim run's files, so choose another --out")
            foreign = foreign_files(path)
            if foreign:
                raise RunFolderProblem(f"{flag}: {foreign[0]} is not the file cosim wrote there; --overwrite "
                                       "removes only what cosim wrote and would write over it, so move it or "
                                       "choose another --out")
            try:
                clear_run_folder(path)  # only what cosim wrote; the user's own files stay
            except OSError as exc:
                raise RunFolderProblem(f"{flag}: cannot remove the old run ({exc.strerror or exc})") from None
        elif any(path.iterdir()):
            inner = next(iter(sorted(p.parent for p in path.rglob("run.json"))), None)
            why = f"runs are inside it ({inner})" if inner else "it holds other files"
            raise RunFolderProblem(f"{flag}: {why}; a run goes into a new or empty folder, or one holding a run "
                                   "(with --overwrite)")
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".cosim-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise RunFolderProblem(f"{flag}: cannot write there ({exc.strerror or exc})") from None
    return path, not existed
