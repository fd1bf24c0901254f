"""Holding back an interrupting signal while files must change together (no heavy imports: the
CLI's signal handler uses it, and a signal may come while anything else is being imported).

``critical()`` blocks defer the KeyboardInterrupt of the CLI's SIGINT/SIGTERM handler to the
block's end; ``held()`` defers it further, to the next ``critical`` end or ``raise_pending()``.
"""

from __future__ import annotations

from contextlib import contextmanager

__all__ = ["CRITICAL", "critical", "held", "raise_pending"]


class _Critical:
    """A section during which the CLI's SIGINT/SIGTERM handler defers its KeyboardInterrupt."""

    depth = 0
    pending = False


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


@contextmanager
def critical():
    """Hold back an interrupting signal until the block is done (see cosim.cli)."""
    CRITICAL.depth += 1
    try:
        yield
    finally:
        _leave()
