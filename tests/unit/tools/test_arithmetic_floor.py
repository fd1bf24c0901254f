"""tools/arithmetic_floor.py: the counters it puts around the model's formulas, and its floor."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import tool_module


@pytest.fixture(scope="module")
def tool():
    return tool_module("arithmetic_floor")


def test_the_floor_is_each_terms_count_times_the_cost_of_its_calls(tool):
    run = {"counts": {"rho": 1000, "a": 2000, "measure": 500}, "sim_s": 10.0, "wall_s": 4.0}
    costs = {"pow": 20.0, "exp": 5.0, "sqrt": 1.0, "hypot": 10.0}
    fl = tool.floor(run, costs)
    # by hand: rho 4 pow + exp + 2 sqrt + hypot = 97 ns; a pow + exp + hypot = 35 ns; measure 2 pow = 40 ns
    assert fl["terms_s"] == pytest.approx({"rho": 97e-6, "a": 70e-6, "measure": 20e-6})
    assert fl["total_s"] == pytest.approx(187e-6)
    assert fl["share_of_4x"] == pytest.approx(187e-6 / 2.5)


def test_the_counters_see_every_candidate_link_and_every_delivery_and_leave_the_engine_as_it_was(tool):
    import cosim.engines.des.radio.medium as med
    import cosim.models.step as step
    from cosim.engines.des.radio.receivers import RssiReceiver

    before = (step.rho_printed, med.reception_probability, RssiReceiver.measure)
    run = tool.count_run(20, 2.0)
    assert (step.rho_printed, med.reception_probability, RssiReceiver.measure) == before
    c = run["counts"]
    assert run["quality"] == "rssi" and run["delivered"] > 1000
    assert c["a"] == run["candidates"]  # a(r) once per candidate link of every window
    assert c["measure"] >= run["delivered"]  # draws past a window's cut are measured again
    assert 0 < c["rho"] <= c["a"]  # links in use at the ticks: at most one per entry
    costs = tool.element_costs(size=1000, calls=3, rounds=2)
    assert set(costs) == {"pow", "exp", "sqrt", "hypot"} and all(v > 0 for v in costs.values())


def test_the_libm_check_counts_results_that_differ_from_the_c_librarys(tool):
    got = tool.libm_mismatches(values=2000)
    assert set(got) == {"exp", "pow r^5", "pow r^3", "pow 10^x", "pow q^y", "sqrt", "hypot"}
    assert all(0 <= v <= 2000 for v in got.values())
    # a numpy function off by one bit in the last place everywhere is seen everywhere
    off = tool.libm_mismatches(values=2000, funcs={"sqrt": lambda x: np.nextafter(np.sqrt(x), np.inf)})
    assert off["sqrt"] == 2000 and off["hypot"] == got["hypot"]
