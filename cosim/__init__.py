"""cosim: a discrete-event network-plus-mobility co-simulator for UAV swarms.

This package holds everything that runs: config loading and validation, the
engines (``des``, the co-simulation, a package of its parts; ``lockstep``,
the paper's discrete-time loop), the behaviours they run, the recorder,
sweeps and the CLI. The mathematics lives in the ``models`` package, which
imports nothing from here.
"""

__version__ = "0.1.0"
