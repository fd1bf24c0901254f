"""The candidate lists are rebuilt when an agent may outrun their margin, and only then."""

import inspect

import pytest

from cosim.engines.des.radio.medium import Medium
from cosim.runs.bench import workload_config
from cosim.runs.runner import run_experiment


def _rebuilds_by_caller(cfg, tmp_path, monkeypatch):
    plain, callers = Medium.rebuild, []

    def rebuild(self, t):
        callers.append(inspect.stack()[1].function)
        plain(self, t)

    monkeypatch.setattr(Medium, "rebuild", rebuild)
    run_experiment(cfg, tmp_path)
    return callers


@pytest.mark.slow
def test_a_vehicle_commanded_past_its_envelope_rebuilds_no_candidates(tmp_path, monkeypatch):
    """The candidate margin is twice the fastest flight; a multirotor flies at most its bound, however fast it
    is commanded, so a tick never rebuilds the candidates for it (the point model flies what it is told and does)."""
    cfg = workload_config("swarm", 30, 2.0, sets=("controller.gradient.gain=40.0",))  # commands far past 20 m/s
    callers = _rebuilds_by_caller(cfg, tmp_path / "flown", monkeypatch)
    assert callers.count("topology") == 19 and "_hold_range" not in callers  # at 0.1 s, ..., 1.9 s
    point = workload_config("swarm", 30, 2.0, sets=("controller.gradient.gain=40.0", 'vehicle.model="point"'))
    assert "_hold_range" in _rebuilds_by_caller(point, tmp_path / "point", monkeypatch)
