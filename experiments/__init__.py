"""The shipped experiment configs (TOML), installed as ``cosim.experiments``: ``cosim list`` shows
them and ``cosim init NAME DIR`` copies one (cosim/cli/scenarios.py)."""
