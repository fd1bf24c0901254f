"""Jammer localisation: clusters by distance, recency weights, and the error against the truth on a
known configuration (points on a circle round a disc: centre error 0, IoU near 1)."""

import math

import numpy as np
import pytest

from cosim.analysis.load import load_run
from cosim.config import load_config
from cosim.models.geometry import Disc, Rect
from cosim.models.localise import clusters, disc_iou, estimate
from cosim.runs.runner import run_experiment
from tests.conftest import PAPER


def test_clusters_separate_jammers_and_weights_follow_recency():
    pts = np.array([[0, 0], [10, 0], [20, 0], [100, 0], [110, 0]], float)
    assert clusters(pts, 15.0).tolist() == [0, 0, 0, 1, 1]
    assert clusters(pts, 5.0).tolist() == [0, 1, 2, 3, 4]
    det = np.array([0.0, 0.0, 10.0, 0.0, 0.0])
    e = estimate(pts[:3], det[:3], 10.0, 15.0, half_life_s=10.0)[0]
    w = np.array([0.5, 0.5, 1.0])  # ages 10, 10, 0 with a 10 s half-life
    assert e["x_m"] == pytest.approx((w * pts[:3, 0]).sum() / w.sum())
    assert e["n_points"] == 3 and e["hull_area_m2"] == 0.0  # collinear
    sq = estimate(np.array([[0, 0], [4, 0], [4, 4], [0, 4]], float), np.zeros(4), 0.0, 10.0)[0]
    assert sq["hull_area_m2"] == pytest.approx(16.0) and sq["radius_m"] == pytest.approx(math.hypot(2, 2))


def test_disc_iou():
    assert disc_iou(0, 0, 10, Disc(0, 0, 10)) > 0.98
    assert disc_iou(0, 0, 10, Disc(50, 0, 10)) == 0.0
    half = disc_iou(0, 0, 10, Rect(0, -20, 20, 20))  # the right half of the disc inside a big box
    assert half == pytest.approx(math.pi * 50 / (800 + math.pi * 50), abs=0.01)


def _lens_iou(r1, r2, d):
    """The IoU of two discs from the area of their lens (closed form)."""
    if d >= r1 + r2:
        inter = 0.0
    elif d <= abs(r1 - r2):
        inter = math.pi * min(r1, r2) ** 2
    else:
        inter = (r1 * r1 * math.acos((d * d + r1 * r1 - r2 * r2) / (2 * d * r1))
                 + r2 * r2 * math.acos((d * d + r2 * r2 - r1 * r1) / (2 * d * r2))
                 - 0.5 * math.sqrt((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2)))
    return inter / (math.pi * (r1 * r1 + r2 * r2) - inter)


@pytest.mark.parametrize("r1, r2, d", [(10, 10, 5), (20, 10, 7), (10, 30, 15), (2000, 30, 1990), (800, 30, 300)])
def test_disc_iou_against_the_lens_formula(r1, r2, d):
    # an estimate far larger than the area (a wide cluster of false detections) costs no more
    assert disc_iou(d, 0.0, r1, Disc(0.0, 0.0, r2)) == pytest.approx(_lens_iou(r1, r2, d), rel=0.01, abs=2e-4)


def test_known_points_on_a_circle_localise_the_disc_exactly(tmp_path):
    from cosim.analysis.localisation import localisation_error

    a = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    ring = np.stack([50 + 20 * np.cos(a), 50 + 20 * np.sin(a)], 1).round(9).tolist()
    cfg = load_config(PAPER / "fig3.toml", ["localisation.enabled=true", "time.duration_s=20.0",
                                            f"jamming.known_points_m={ring}",
                                            'jamming.areas=[{kind="disc", center_m=[50.0, 50.0], radius_m=20.0}]'])
    run_experiment(cfg, tmp_path / "run")
    r = load_run(tmp_path / "run")
    err = localisation_error(r)
    assert len(err) == 21 and (err.agent == -1).all() and (err.n_points == 12).all()
    assert np.allclose(err.centre_error_m, 0.0, atol=1e-9) and np.allclose(err.radius_m, 20.0)
    assert (err.iou > 0.97).all() and (err.truth == "area 0").all()


@pytest.mark.slow
def test_each_des_agent_estimates_from_the_points_it_knows(tmp_path):
    cfg = load_config(PAPER / "fig6_cosim.toml", ["localisation.enabled=true", "time.duration_s=150.0",
                                                  'logging.packets="counters"'])
    run_experiment(cfg, tmp_path / "run")
    r = load_run(tmp_path / "run")
    est, ev = r.estimates, r.events
    det, learned = ev[ev.kind == "jam_detected"], ev[ev.kind == "jam_learned"]
    assert len(est) > 100
    for (t, agent), g in est.groupby(["t_s", "agent"]):
        # a sample at t comes before the ticks at t (their detections), after the arrivals by t
        n = int(((det.agent == agent) & (det.t_s < t)).sum() + ((learned.agent == agent) & (learned.t_s <= t)).sum())
        assert g.n_points.sum() == n, (t, agent)
    assert r.plot()["localisation"].is_file()
