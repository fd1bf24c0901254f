"""detection.jam_point_ttl_s: a jam point is forgotten that long after its detection, by every
agent that knows it, whenever it learned it (the detection time travels with the point)."""

import numpy as np
import pytest

from cosim.analysis.load import load_run
from cosim.config import load_config
from cosim.runs.runner import run_experiment
from tests.conftest import PAPER

# the square switches off at 120 s: the swarm detected it, and may later pass where it was
SETS = ["jamming.areas.0.active_s=[0.0, 120.0]", "time.duration_s=160.0"]


def run(tmp_path, name, *extra):
    cfg = load_config(PAPER / f"{name}.toml", SETS + list(extra))
    run_experiment(cfg, tmp_path)
    return load_run(tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig6", "fig6_cosim"])
def test_expired_points_no_longer_steer_anyone(tmp_path, name):
    ttl = 5.0
    with_ttl = run(tmp_path / "ttl", name, f"detection.jam_point_ttl_s={ttl}")
    ev = with_ttl.events
    det = ev[ev.kind == "jam_detected"]
    assert len(det) > 0
    a = with_ttl.agents
    h = 1.0
    # after the last detection has expired (steps start at t - h), no agent has an avoidance or edge term
    late = a[a.t_s - h >= det.t_s.max() + ttl]
    assert len(late) and (late.f2 == 0).all() and (late.f3 == 0).all()
    # while points are fresh they do act
    assert (a[a.t_s - h < det.t_s.max() + ttl][["f2", "f3"]].to_numpy() > 0).any()
    # without the expiry the same run keeps steering around the old points after that time
    keep = run(tmp_path / "keep", name)
    k_det = keep.events[keep.events.kind == "jam_detected"]
    late_keep = keep.agents[keep.agents.t_s - h >= k_det.t_s.max() + ttl]
    assert (late_keep[["f2", "f3"]].to_numpy() > 0).any()


def test_knowledge_forgets_by_detection_time_not_learning_time():
    from cosim.engines.des.knowledge import JamKnowledge

    events = []
    kn = JamKnowledge(3, [(0.0, 0.0)], 50.0, lambda *a, **k: events.append(a), lambda i, t: np.zeros(2), ttl_s=10.0)
    pid = kn.add_point(5.0, 0.0, 4.0, detector=0)
    kn.add_known(0, pid, 0)
    kn.learn(1, pid, 13.0, peer=0, hops=1)  # learned late: still expires at 4 + 10
    q = np.array([[4.0, 0.0], [4.0, 0.0], [4.0, 0.0]])
    near, d0 = kn.nearest(q, 9.0)
    assert np.allclose(near[:2], [5.0, 0.0]) and not np.isinf(d0[2])  # agent 2: the config point at 0
    near, d0 = kn.nearest(q, 13.9)
    assert np.allclose(near[1], [5.0, 0.0])
    near, d0 = kn.nearest(q, 14.0)  # expired for both; the config point (t = 0) expired at 10
    assert np.isinf(d0).all()
    assert kn.knows_at(1, 5.0, 0.0, 13.0) and not kn.knows_at(1, 5.0, 0.0, 14.0)
