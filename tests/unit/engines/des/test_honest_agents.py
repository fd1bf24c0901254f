"""An agent decides on what it received and measured, nothing else (counterfactual tests).

Two copies of one run are stopped at the same instant, after agent j's last beacon before
agent i's next tick reached i. In one copy the truth changes (j jumps, a jammer appears over
i); no packet moves in between. i's step at the tick must not change: it depends only on what
i received. Changing what i received (a position in its table, a measured quality) must.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.config import config_to_dict, load_config
from cosim.engines.des.engine import DesEngine
from cosim.engines.scenario import build_scenario
from cosim.models.geometry import Rect
from cosim.recording.observer import Observer
from cosim.recording.recorder import Recorder
from cosim.recording.run_folder import RunFolder
from tests.conftest import PAPER


def _engine(tmp_path, *sets):
    cfg = load_config(PAPER / "fig6_cosim.toml", ["time.duration_s=80.0", 'logging.packets="counters"', *sets])
    sc = build_scenario(cfg)
    folder = RunFolder(tmp_path, config_to_dict(cfg), cfg.seed, "des", ("agents", "events", "metrics"), 1000)
    eng = DesEngine(cfg, sc, Recorder(folder, Observer(sc, False)))
    eng.start()
    return eng


def _last_beacon_before(eng, j, t):
    """The send time of agent j's last beacon before t."""
    ph, per = float(eng.radio.phases[j]), eng.cfg.beacon.period_s
    return ph + np.floor((t - ph) / per) * per


#: the shared channel without medium access (so every beacon is on air within 8 ms of its instant)
SINR = ('medium.channel="sinr"', 'medium.mac="none"')


@pytest.mark.slow
@pytest.mark.parametrize("channel", [(), SINR], ids=["paper", "sinr"])
@pytest.mark.parametrize("tick", [40.0, 61.0])
def test_what_happens_to_the_truth_after_the_last_beacon_changes_nothing_in_the_next_step(tmp_path, tick, channel):
    i, j = 0, 1
    base = _engine(tmp_path / "a", *channel)
    t_b = _last_beacon_before(base, j, tick)
    t_cut = (t_b + 0.02 + tick) / 2  # after that beacon arrived (every delay < 10 ms), before the tick
    assert t_b + 0.01 < t_cut < tick and _last_beacon_before(base, j, t_cut) == t_b
    base.env.run(until=t_cut)
    other = _engine(tmp_path / "b", *channel)
    other.env.run(until=t_cut)
    # the truth changes: j jumps 30 m, and a new jammer appears over i
    other.motion.q0[j] += [30.0, -30.0]
    q_i = other.motion.position(i, t_cut)
    other.medium.sc = other.medium.sc.__class__(**{**other.medium.sc.__dict__,
                                                   "areas": (Rect(q_i[0] - 5, q_i[1] - 5, q_i[0] + 5, q_i[1] + 5),),
                                                   "windows": ((-np.inf, np.inf),)})
    other.medium.boxes = [a.bbox() for a in other.medium.sc.areas]
    other.medium.windows = list(other.medium.sc.windows)
    va, vb = base.control.views(tick), other.control.views(tick)
    sa, sb = base.control.behaviour.step(va), other.control.behaviour.step(vb)
    np.testing.assert_array_equal(sa.taken[i], sb.taken[i])
    np.testing.assert_array_equal(sa.isolated[i], sb.isolated[i])
    # i's view is the same, entry by entry
    mi_a, mi_b = va.links_of(i), vb.links_of(i)
    assert len(mi_a) >= 2 and j in va.link_peer[mi_a]  # i knows j (and another): the check has something to hold
    np.testing.assert_array_equal(va.link_position[mi_a], vb.link_position[mi_b])
    np.testing.assert_array_equal(va.link_quality[mi_a], vb.link_quality[mi_b])
    # ...while j's own step does see its own new position
    assert not np.array_equal(sa.taken[j], sb.taken[j])


def test_what_an_agent_received_does_change_its_step(tmp_path):
    i, j, tick = 0, 1, 40.0
    base = _engine(tmp_path / "a")
    base.env.run(until=tick - 1e-6)
    other = _engine(tmp_path / "b")
    other.env.run(until=tick - 1e-6)
    base.sharing.read_arrived_beacons(None, tick)
    other.sharing.read_arrived_beacons(None, tick)
    assert other.tables.entry_t_rx[i, j] > tick - 0.3  # a valid entry of j in i's table
    other.tables.entry_x[i, j] += 5.0  # i received another position from j
    sa = base.control.behaviour.step(base.control.views(tick))
    sb = other.control.behaviour.step(other.control.views(tick))
    assert not np.array_equal(sa.computed[i], sb.computed[i])
    other.tables.entry_quality[i, :] = 0.5  # and i measured every link below P_T: no neighbour left
    sc = other.control.behaviour.step(other.control.views(tick))
    assert sc.isolated[i] and not sa.isolated[i]


def test_the_view_has_no_field_of_ground_truth(tmp_path):
    eng = _engine(tmp_path)
    eng.env.run(until=10.5)
    v = eng.control.views(11.0)
    fields = set(v.__dataclass_fields__)
    assert not fields & {"jammed", "link_jammed", "areas", "true_position", "p_receive"}
    assert v.link_phi is None  # the oracle's phi is lockstep's only
    # table entries are what the beacon carried and what the receiver measured
    assert eng.tables.FIELDS == ("t_rx", "t_tx", "x", "y", "vx", "vy", "quality")
