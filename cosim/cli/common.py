"""What the commands share: bad input as one line (``UsageProblem``, ``fail``, exit status 2),
loading a config with the command's options, its warnings on stderr, the run-folder and time
arguments, and the signal handling of a command that writes (``raise_interrupt``)."""

from __future__ import annotations

from pathlib import Path

import click

from cosim.config import load_config
from cosim.config.warnings import config_warnings
from cosim.errors import CosimError
from cosim.recording.signals import CRITICAL, SignalInterrupt

EXIT_USAGE = 2


class UsageProblem(CosimError):
    """Bad input found by cosim itself (not by click)."""


def fail(msg: str) -> None:
    click.echo(f"cosim: error: {msg}", err=True)


def load(config: str, overrides: tuple[str, ...], seed: int | None, engine: str | None):
    extra = list(overrides)
    if seed is not None:
        extra.append(f"seed={seed}")
    if engine is not None:
        extra.append(f'engine="{engine}"')
    return load_config(config, extra)


def drop_if_empty(path: Path, created: bool) -> bool:
    """Remove a run folder this command made if nothing was written into it."""
    try:
        if created and path.is_dir() and not any(path.iterdir()):
            path.rmdir()
            return True
    except OSError:
        pass
    return False


def warn(source: str, cfg, overrides=()) -> None:
    """The config's warnings on stderr (one a --set made deliberate is left out: config_warnings)."""
    from cosim.config.raw import given_keys

    for w in config_warnings(cfg, given_keys(list(overrides))):
        click.echo(f"cosim: warning: {source}: {w}", err=True)


STOPPING = {"now": False, "once": False}  # once: `cosim run` ignores signals after the first


def raise_interrupt(signum, frame):  # SIGTERM ends a run like Ctrl-C: files closed, marked interrupted
    if STOPPING["once"]:
        if STOPPING["now"]:  # the run is already ending: a second signal must not cut its clean-up short
            return
        STOPPING["now"] = True
        CRITICAL.requested = True  # raised again at the next sample if the interrupt below is lost

    if CRITICAL.depth:  # the recorder is writing one sample into two tables: let it finish
        CRITICAL.pending = True
        return
    raise SignalInterrupt(signum)


def run_folder_arg(path: str) -> Path:
    p = Path(path)
    if not p.exists():
        raise UsageProblem(f"{p}: no such folder")
    if not (p / "run.json").is_file():
        raise UsageProblem(f"{p}: not a run folder (no run.json) nor a sweep folder (no sweep.json)")
    return p


def writing(what: str, exc: OSError) -> UsageProblem:
    where = exc.filename or what
    return UsageProblem(f"{where}: cannot write ({exc.strerror or exc})")


def times(text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        vals = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise UsageProblem(f"--at {text!r}: expected comma-separated times in seconds, e.g. --at 0,50,200") from None
    if not vals or any(v != v or v < 0 for v in vals):
        raise UsageProblem(f"--at {text!r}: expected one or more times >= 0 in seconds")
    if len(vals) > MAX_AT:
        raise UsageProblem(f"--at: {len(vals)} times given; at most {MAX_AT} (each is a figure of its own)")
    return vals


#: snapshot times ``cosim plot --at`` takes (each is a figure: 600 took 159 s and 1.6 GB)
MAX_AT = 50


def say_oracles(source: str, oracles: list[str]) -> None:
    for o in oracles:
        click.echo(f"cosim: oracle: {source}: {o}", err=True)
