"""The progress bar of ``cosim run``: simulated time on stderr, only on a terminal, and only once
a run has taken PROGRESS_DELAY_S of wall time (``COSIM_PROGRESS_DELAY_S`` changes it)."""

from __future__ import annotations

import os
import sys

__all__ = ["Progress", "progress_bar", "PROGRESS_DELAY_S"]


class Progress:
    """A progress bar of simulated time on stderr: only on a terminal, and only once a run has
    taken PROGRESS_DELAY_S of wall time (short runs print nothing extra)."""

    def __init__(self, total_s: float, stream, delay_s: float):
        from tqdm import tqdm

        try:
            sized = os.get_terminal_size(stream.fileno()).columns > 0
        except (OSError, ValueError, AttributeError):
            sized = False
        self.bar = tqdm(total=total_s, unit="sim s", file=stream, delay=delay_s, leave=False,
                        dynamic_ncols=sized, ncols=None if sized else 80,
                        bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} sim s [{elapsed}<{remaining}, {rate_fmt}]")

    def to(self, t_s: float) -> None:
        self.bar.update(t_s - self.bar.n)

    def close(self) -> None:
        self.bar.close()


PROGRESS_DELAY_S = 3.0


def progress_bar(cfg, stream=None):
    stream = stream or sys.stderr
    try:
        tty = stream.isatty()
    except (AttributeError, ValueError):
        tty = False
    if not tty:
        return None
    delay = float(os.environ.get("COSIM_PROGRESS_DELAY_S", PROGRESS_DELAY_S))
    return Progress(cfg.time.duration_s, stream, delay)
