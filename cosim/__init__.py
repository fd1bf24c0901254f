"""cosim: a discrete-event network-plus-mobility co-simulator for UAV swarms.

The Python API (``cosim/api.py``)::

    import cosim
    cfg = cosim.load_config("experiments/paper/fig6_cosim.toml", {"time.duration_s": 60})
    run = cosim.run(cfg, out="runs/try1")       # a Run: .info, .agents, .events, .metrics, .packets, .plot()
    run = cosim.load("runs/try1")               # read back
    summary = cosim.sweep("experiments/sweeps/smoke.toml")

This package holds everything that runs: config loading and validation, the engines (``des``,
the co-simulation; ``lockstep``, the paper's discrete-time loop), the behaviours they run, the
recorder, sweeps and the CLI; ``cosim.models`` (the mathematics, importing nothing else of
cosim) and ``cosim.analysis`` (reading run folders back) are installed inside it.
"""

__version__ = "0.1.0"

__all__ = ["load_config", "run", "load", "sweep", "RunConfig", "ConfigError", "Run", "DamagedRun", "Protocol",
           "__version__"]

_API = {"load_config": "api", "run": "api", "load": "api", "sweep": "api", "RunConfig": "config",
        "ConfigError": "config", "Run": "analysis.load", "DamagedRun": "analysis.load", "Protocol": "protocol"}


def __getattr__(name: str):  # imported on first use: `import cosim` (and the command's start) stays fast
    if name in _API:
        import importlib

        return getattr(importlib.import_module(f"cosim.{_API[name]}"), name)
    raise AttributeError(f"module 'cosim' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_API])
