"""The analysis tests draw every figure many times: at 50 dpi instead of 150 (what a figure shows
does not depend on its resolution; the tests that check the resolution set their own)."""

import pytest


@pytest.fixture(autouse=True)
def _low_dpi(monkeypatch):
    from cosim.analysis.plotting import _OPTS

    monkeypatch.setitem(_OPTS, "dpi", 50)
