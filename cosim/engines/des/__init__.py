"""The ``des`` engine: the paper's controller, but every agent knows only what its radio received.

A package whose modules are its parts:

==================  ==============================================================
``scheduling``      the only module that touches SimPy's internals: ``Priority``,
                    pre-triggered events at a priority or exact time, the heap's head
``motion``          held displacements: where every agent is at any instant
``tables``          neighbour tables built from received beacons only
``knowledge``       the registry of detected jam points, who knows which, nearest known
``sharing``         piggyback / flood / oracle behind one interface
``medium``          candidates, loss, jamming, delay, counters, the packet log
``beacons``         the radio: beacon windows (a single beacon is a window of one),
                    flooded reports
``control``         the agents' batched control tick around the configured behaviour
``engine``          wires the parts and runs the SimPy processes
==================  ==============================================================

docs/architecture.md draws how they fit.
"""

from cosim.engines.des.engine import DesEngine, run_des

__all__ = ["DesEngine", "run_des"]
