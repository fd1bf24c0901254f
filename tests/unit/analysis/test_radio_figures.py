"""The shared channel's analysis: causes by distance from the log, the SINR map from the link
budget (computed here by hand), and the figures cosim plot writes for such a run."""

import math

import numpy as np
import pytest

ROOT = __import__("pathlib").Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def sinr_run(tmp_path_factory):
    import cosim

    return cosim.run(ROOT / "experiments" / "radio" / "fig6_sinr.toml", out=tmp_path_factory.mktemp("r") / "run",
                     overrides={"time.duration_s": 60})


def test_causes_by_distance_count_the_log(sinr_run):
    from cosim.analysis.radio import cause_by_distance

    d = cause_by_distance(sinr_run, 10.0)
    pk = sinr_run.packets
    assert d.n.sum() == len(pk)
    for (lo, cause), n in d.set_index(["distance_lo_m", "cause"]).n.items():
        assert n == int(((pk.distance_m >= lo) & (pk.distance_m < lo + 10) & (pk.cause == cause)).sum())
    assert np.allclose(d.groupby("distance_lo_m").fraction.sum(), 1.0)


def test_sinr_map_is_the_link_budget(sinr_run):
    from cosim.analysis.radio import sinr_map

    xs, ys, m, thr, r_ref = sinr_map(sinr_run.config, 10.0, ((0, 100), (0, 100)), step_m=5.0)
    # by hand: beacon from r* (0 dBm, 40 dB at 1 m, exponent 3) over noise + the -8.6 dBm jammer at (50, 50)
    x, y = 80.0, 35.0
    sig = 10 ** ((-40 - 30 * math.log10(r_ref)) / 10)
    noise = 10 ** ((-174 + 10 * math.log10(2e6) + 10) / 10)
    jam = 10 ** ((-8.6 - 40 - 30 * math.log10(math.hypot(x - 50, y - 50))) / 10)
    k, i = int(np.argmin(np.abs(ys - y))), int(np.argmin(np.abs(xs - x)))
    assert m[k, i] == pytest.approx(10 * math.log10(sig / (noise + jam)), abs=1e-9)
    assert r_ref == pytest.approx(32.065, abs=1e-3) and thr == pytest.approx(6.877, abs=1e-3)


@pytest.mark.slow  # a few seconds: the full suite runs it
def test_cosim_plot_writes_the_shared_channels_figures(sinr_run, capsys):
    from tests.conftest import cli_in_process

    code, out, err = cli_in_process(capsys, "plot", sinr_run.path)
    assert code == 0, err
    figs = sinr_run.path / "figures"
    assert (figs / "delivery_by_cause.png").stat().st_size > 10_000
    assert (figs / "sinr_map.png").stat().st_size > 10_000
    assert not (figs / "delivery.png").exists()  # the paper channel's a(r) figure is not this channel's
