"""Holding back an interrupting signal while files must change together (no heavy imports: the
CLI's signal handler uses it, and a signal may come while anything else is being imported).

``critical()`` blocks defer the KeyboardInterrupt of the CLI's SIGINT/SIGTERM handler to the
block's end; ``held()`` defers it further, to the next ``critical`` end or ``raise_pending()``.

A KeyboardInterrupt raised by a signal handler while a finalizer runs (an object's ``__del__``, a
weakref callback, the garbage collector) is printed and dropped by Python, and ``cosim run``
ignores the signals after the first (they must not cut the closing of the files short). So the
first signal is also remembered (``CRITICAL.requested``) until the interrupt reaches the runner,
and the recorder calls ``poll()`` after every sample: an interrupt that was lost is raised there.
And ``on_interrupt``, which arms the CLI's handler, also keeps Python from printing such a dropped
interrupt ("Exception ignored in ... Traceback"): it delivers the signal again instead, and the
handler raises at the next point where an exception can propagate (or, in ``cosim run`` after
the first signal, ignores it and leaves it to ``poll``).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from contextlib import contextmanager

__all__ = [
    "SignalInterrupt",
    "CRITICAL",
    "critical",
    "held",
    "raise_pending",
    "poll",
    "seen",
    "forget_caught_interrupts",
    "on_interrupt",
]


class SignalInterrupt(KeyboardInterrupt):
    """The KeyboardInterrupt of a signal the CLI handles (``signum``: which one, None when it was
    held back and raised later)."""

    def __init__(self, signum: int | None = None):
        super().__init__("signal" if signum is None else f"signal {signum}")
        self.signum = signum

    def __reduce__(self):  # pickled (to a sweep's client): rebuilt from the signal, not the text
        return SignalInterrupt, (self.signum,)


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
        raise SignalInterrupt()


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
        raise SignalInterrupt()


def poll() -> None:
    """Raise the interrupt a signal asked for if it is held back past its block or was lost (see
    the module docstring); outside ``critical`` and ``held`` blocks only."""
    if CRITICAL.depth == 0 and (CRITICAL.pending or CRITICAL.requested):
        CRITICAL.pending = CRITICAL.requested = False
        raise SignalInterrupt()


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


#: the signals that end a command like Ctrl-C: SIGINT, SIGTERM and SIGHUP (a closed terminal, a
#: dropped ssh session), where the platform has it
STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))


def on_interrupt(handler) -> dict:
    """Install ``handler`` for SIGINT, SIGTERM and SIGHUP (``STOP_SIGNALS``) and return the
    handlers it replaced; from then on a ``SignalInterrupt`` that a finalizer dropped is delivered
    again, not printed (see the module docstring)."""
    global _previous_hook, _armed
    if sys.unraisablehook is not _again:
        _previous_hook = sys.unraisablehook
        sys.unraisablehook = _again
    _armed = handler
    return {s: signal.signal(s, handler) for s in STOP_SIGNALS}


_previous_hook = sys.unraisablehook
_armed = None  # the handler on_interrupt installed (only its interrupts are delivered again)


def _again(u) -> None:
    e = u.exc_value
    signum = (e.signum or signal.SIGINT) if isinstance(e, SignalInterrupt) else None
    if signum is None or not _still_armed(signum):
        _previous_hook(u)
        return
    # dropped where it was raised (a finalizer): the same signal once more, sent from another
    # thread a moment later, when the main thread has left the finalizer (sent from here, its
    # handler would run in this hook, which drops it as well); dropped again, it is sent again
    threading.Thread(target=_send, args=(signum,), name="cosim-interrupt-again", daemon=True).start()


def _still_armed(signum: int) -> bool:
    """The CLI's handler is still the one for ``signum`` (a command done has put the old one back)."""
    return _armed is not None and signal.getsignal(signum) is _armed


def _send(signum: int) -> None:
    time.sleep(0.01)
    if _still_armed(signum):
        os.kill(os.getpid(), signum)
