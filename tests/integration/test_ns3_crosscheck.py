"""cosim's shared channel against ns-3's lr-wpan, without ns-3: ns-3's delivery ratios, measured
by tools/ns3_crosscheck.py on the same layouts, are kept in tests/data/ns3_crosscheck.json; cosim
runs the fast subset of those layouts here. With ns-3's channel assessment (``cca_sense = "end"``)
it must land within 0.03 of ns-3 everywhere; as it ships (the whole 128 us assessment senses) it
defers more under load, so it delivers at most 0.045 less and never more than 0.03 more
(docs/radio.md, "Side by side with ns-3")."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import ROOT, tool_module

DATA = json.loads((ROOT / "tests" / "data" / "ns3_crosscheck.json").read_text())
XC = tool_module("ns3_crosscheck")
QUICK = XC.cases(quick=True)
TOLERANCE = 0.03  # the criterion of agreement; every quick case's seed spread is below 0.02


def test_the_data_file_holds_every_case_of_the_script():
    assert set(DATA["cases"]) == {XC.key(c) for c in XC.cases()}
    assert DATA["seeds"] >= 3 and all(len(v["ns3"]) == DATA["seeds"] for v in DATA["cases"].values())
    assert DATA["airtime_s"] == pytest.approx(36 * 8 / 250e3)
    # the ns-3 numbers are not cosim's: the two were measured apart (and differ somewhere)
    assert any(v["ns3"] != v["cosim_at_writing"] for v in DATA["cases"].values())
    assert set(XC.VARIANTS) == {"cosim", "cosim_cca_end"}


#: the quick layouts where cosim as shipped is checked too (contention, where the two CCAs differ)
SHIPPED_TOO = {"domain20"}


@pytest.mark.slow
@pytest.mark.parametrize("case", QUICK, ids=[c["label"] for c in QUICK])
def test_cosim_delivers_what_ns3_delivers_on_the_same_layout(case):
    ns3 = float(np.mean(DATA["cases"][XC.key(case)]["ns3"]))
    with tempfile.TemporaryDirectory() as tmp:
        end, _ = XC.cosim_run(case, 11, Path(tmp), XC.VARIANTS["cosim_cca_end"])
        assert abs(end - ns3) <= TOLERANCE, (case["label"], end, ns3)
        if case["case"] in SHIPPED_TOO:
            shipped, _ = XC.cosim_run(case, 11, Path(tmp), XC.VARIANTS["cosim"])
            assert -1.5 * TOLERANCE <= shipped - ns3 <= TOLERANCE, (case["label"], shipped, ns3)


@pytest.mark.slow
def test_a_wrong_medium_access_fails_the_comparison():
    # the same 20-node domain at G = 1 under pure ALOHA instead of CSMA/CA: far from ns-3
    case = next(c for c in QUICK if c["case"] == "domain20" and c["x"] == 1.0)
    ns3 = float(np.mean(DATA["cases"][XC.key(case)]["ns3"]))
    real = XC.cosim_config

    def aloha(c, seed, sets=None):
        return real(c, seed, sets).with_values({"medium.mac": "aloha"})

    XC.cosim_config = aloha
    try:
        with tempfile.TemporaryDirectory() as tmp:
            got, _ = XC.cosim_run(case, 11, Path(tmp))
    finally:
        XC.cosim_config = real
    assert abs(got - ns3) > 3 * TOLERANCE, (got, ns3)
