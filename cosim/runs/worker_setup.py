"""Run by distributed in each worker process of a local sweep as it starts (its ``preload``).

A terminal's Ctrl-C goes to the whole process group: the workers ignore it, and the sweep's
main process, which takes it, closes them (each worker printed a traceback of its own). The
workers started with the cluster inherit the ignored signal already; this covers one the nanny
restarts after a worker died.
"""

from __future__ import annotations

import signal


def dask_setup(worker) -> None:  # noqa: ARG001  (distributed's preload hook)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
