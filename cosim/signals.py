"""Holding back an interrupting signal while files must change together (no heavy imports: the
CLI's signal handler uses it, and a signal may come while anything else is being imported).

``critical()`` blocks defer the KeyboardInterrupt of the CLI's SIGINT/SIGTERM handler to the
block's end; ``held()`` defers it further, to the next ``critical`` end or ``raise_pending()``.

A KeyboardInterrupt raised by a signal handler while a finalizer runs (an object's ``__del__``, a
weakref callback, the garbage collector) is printed and dropped by Python, and ``cosim run``
ignores the signals after the first (they must not cut the closing of the files short). So the
first signal is also remembered (``CRITICAL.requested``) until the interrupt reaches the runner,
and the recorder calls ``poll()`` after every sample: an interrupt that was lost is raised there.
"""

from __future__ import annotations

from contextlib import contextmanager

__all__ = ["CRITICAL", "critical", "held", "raise_pending", "poll", "seen", "forget_caught_interrupts"]


class _Critical:
    """A section during which the CLI's SIGINT/SIGTERM handler defers its KeyboardInterrupt."""

    depth = 0
    pending = False
    #: a signal asked the run to stop and the runner has not seen the interrupt yet
    requested = False


CRITICAL = _Critical()


def _leave() -> None:
    CRITICAL.depth -= 1
    if CRITICAL.depth == 0 and CRITICAL.pending:
        CRITICAL.pending = False
        raise KeyboardInterrupt("signal")


@contextmanager
def held():
    """Hold back an interrupting signal during the block, and leave it pending afterwards: the
    next ``critical`` block's end (or ``raise_pending``) raises it. For code whose caller must
    have its result before an interrupt can be handled (opening a run folder)."""
    CRITICAL.depth += 1
    try:
        yield
    finally:
        CRITICAL.depth -= 1


def raise_pending() -> None:
    """Raise the KeyboardInterrupt a ``held`` block kept back, if any."""
    if CRITICAL.depth == 0 and CRITICAL.pending:
        CRITICAL.pending = False
        raise KeyboardInterrupt("signal")


def poll() -> None:
    """Raise the interrupt a signal asked for if it is held back past its block or was lost (see
    the module docstring); outside ``critical`` and ``held`` blocks only."""
    if CRITICAL.depth == 0 and (CRITICAL.pending or CRITICAL.requested):
        CRITICAL.pending = CRITICAL.requested = False
        raise KeyboardInterrupt("signal")


def seen() -> None:
    """The interrupt has reached the runner: nothing is left to raise again."""
    CRITICAL.pending = CRITICAL.requested = False


@contextmanager
def critical():
    """Hold back an interrupting signal until the block is done (see cosim.cli)."""
    CRITICAL.depth += 1
    try:
        yield
    finally:
        _leave()


def forget_caught_interrupts() -> None:
    """Let the process exit with the status it asks for after an interrupt it caught (the CLI
    calls this on its exit-130 path, once it ignores the signals).

    CPython (3.11) marks a KeyboardInterrupt that leaves code run by ``exec`` or ``eval`` of a
    string, caught or not (namedtuple and dataclass classes are built that way while dask, psutil
    and others are imported, so a Ctrl-C during the imports lands there), and a ``python -m``
    process then ends by killing itself with SIGINT (status -2 to its parent) instead of exiting
    130. Each such evaluation clears the mark when it starts: one here clears it for good."""
    eval("None")  # noqa: S307 (a constant: the evaluation itself is what is needed)
