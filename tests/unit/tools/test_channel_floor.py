"""tools/channel_floor.py: the still channel it runs, and the bound it adds up over the pieces."""

from __future__ import annotations

import pytest

from tests.conftest import tool_module


@pytest.fixture(scope="module")
def tool():
    return tool_module("channel_floor")


def test_the_bound_is_each_pieces_deliveries_at_the_still_cost_of_its_density(tool):
    # still channel: 10 deliveries per transmission at 1.0 us, 30 at 0.5 us
    still = [{"deliveries": 300, "transmissions": 10, "us_per_delivery": 0.5},
             {"deliveries": 100, "transmissions": 10, "us_per_delivery": 1.0}]
    pieces = [{"t0_s": 0.0, "t1_s": 0.0, "transmissions": 0, "deliveries": 0},  # the set-up
              {"t0_s": 0.0, "t1_s": 5.0, "transmissions": 1000, "deliveries": 10_000},  # 10/tx: 1.0 us
              {"t0_s": 5.0, "t1_s": 10.0, "transmissions": 1000, "deliveries": 20_000},  # 20/tx: 0.75 us
              {"t0_s": 10.0, "t1_s": 15.0, "transmissions": 1000, "deliveries": 40_000}]  # 40/tx: outside
    b = tool.bound(pieces, still)
    # by hand: 10,000 x 1.0 + 20,000 x 0.75 + 40,000 x 0.5 (the nearest, flagged) us
    assert b["channel_s"] == pytest.approx(0.045)
    assert b["outside"] == [(10.0, 15.0, 40.0)]
    assert tool.bound(pieces[:3], still)["outside"] == []


def test_the_still_channel_is_the_swarm_workloads_radio_with_nothing_else(tool):
    from cosim.runs.bench import POINT, measure, workload_config

    n = 30
    base = workload_config("swarm", n, 2.0, sets=POINT)
    cfg = tool.still_config(n, 2.0, 1.5)
    assert [[x / 1.5, y / 1.5] for x, y in base.swarm.positions_m] == [list(p) for p in cfg.swarm.positions_m]
    assert cfg.mobility.model == "random_waypoint" and cfg.mobility.speed_mps == 1e-6
    assert cfg.jamming.areas == [] and cfg.sharing.mode == "oracle" and not cfg.detection.enabled
    # the channel, the beacons, the receiver and the tables are the workload's own
    for section in ("medium", "beacon", "receiver"):
        assert getattr(cfg, section) == getattr(base, section), section
    row = measure(cfg, n)
    assert row["control_ticks"] == 0 and row["transmissions"] == n * 20  # a beacon per agent every 0.1 s
    assert row["deliveries"] > 0
    # shrunk, the same agents have more links
    assert measure(tool.still_config(n, 2.0, 2.0), n)["deliveries"] > row["deliveries"]


@pytest.mark.parametrize("args", [["--agents", "10,x"], ["--agents", "1"], ["--shrink", "1.0,0"],
                                  ["--duration", "-1"], ["--still-duration", "1,2"]])
def test_bad_arguments_exit_2_naming_the_option(tool, args, capsys):
    with pytest.raises(SystemExit) as exc:
        tool.main(args)
    assert exc.value.code == 2 and f"argument {args[0]}" in capsys.readouterr().err


def test_the_parts_timers_change_no_count_and_nest_as_printed(tool):
    from cosim.engines.des.engine import DesEngine
    from cosim.engines.des.radio.beacons import Radio
    from cosim.runs.bench import POINT, measure, workload_config

    plain_window, plain_sample = Radio.__dict__["send_window"], DesEngine.__dict__["sample"]
    totals, untime = tool.timed_parts()
    try:
        timed = measure(workload_config("swarm", 30, 3.0, sets=POINT), 30, segment_s=1)
    finally:
        untime()
    assert Radio.__dict__["send_window"] is plain_window and DesEngine.__dict__["sample"] is plain_sample
    plain = measure(workload_config("swarm", 30, 3.0, sets=POINT), 30)
    for k in (
        "transmissions",
        "deliveries",
        "receptions",
        "admitted",
        "beacon_groups",
        "beacons_alone",
        "beacon_reads",
    ):
        assert timed[k] == plain[k], k
    assert [(p["t0_s"], p["t1_s"]) for p in timed["segments"]] == [(0.0, 0.0), (0.0, 1.0), (1.0, 2.0), (2.0, 3.0)]
    tops = [label for *_, label in tool.PARTS if not label.startswith("  ")]
    assert all(totals[t] > 0 for t in tops) and sum(totals[t] for t in tops) <= timed["wall_s"]
    # each indented part is inside the part above it, so their times add up to at most its time
    parent, inside = None, {}
    for *_, label in tool.PARTS:
        if label.startswith("  "):
            inside[parent] = inside.get(parent, 0.0) + totals.get(label, 0.0)
        else:
            parent = label
    assert inside and all(inside[p] <= totals[p] for p in inside)
