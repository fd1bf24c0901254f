"""cosim.protocols.agreed_turn: the earliest proposal for an encounter wins, hop by hop, and the
controller turns with it. The rules are checked on a provider the test drives itself."""

from __future__ import annotations

import pytest

from cosim.protocol import Beacon
from cosim.protocols.agreed_turn import AgreedTurn, preferred_sense


class FakeProvider:
    """A provider whose time, position, known jam points and destination the test sets."""

    def __init__(self, agent, at=(0.0, 0.0), dest=(100.0, 0.0), jams=(), reach=20.0):
        self.agent, self.at, self.dest, self.jams, self.jam_reach_m = agent, at, dest, list(jams), reach
        self.now, self.rows, self.turn, self.timers = 0.0, [], 0, []

    def position(self):
        return self.at

    def destination(self):
        return self.dest

    def nearest_jam_point(self):
        import math

        if not self.jams:
            return None
        d = [math.hypot(x - self.at[0], y - self.at[1]) for x, y in self.jams]
        k = d.index(min(d))
        return (*self.jams[k], d[k])

    def set_turn(self, sign):
        self.turn = sign

    def schedule(self, delay, name=""):
        self.timers.append((self.now + delay, name))

    def log(self, **row):
        self.rows.append(row)


def _agent(i, **kw):
    pv = FakeProvider(i, **kw)
    a = AgreedTurn(i, pv, {})
    a.start()
    return a, pv


def _hear(a, src, fields, t):
    a.provider.now = t
    a.on_beacon(Beacon(src, fields, 0.0, 0.0, t, t, 1.0))


def test_the_preferred_sense_is_the_adaptive_turns():
    """Written out here from eq. (16): the clockwise turn vector, dotted with the way to go."""
    from cosim.models.controllers import turn_vectors

    seen = set()
    for q, jam, dest in (((0, 0), (10, 10), (100, 0)), ((0, 0), (10, -10), (100, 0)), ((5, 5), (0, 20), (0, 50))):
        v, _ = turn_vectors([q], [jam], "clockwise")
        want = 1 if v[0, 0] * (dest[0] - q[0]) + v[0, 1] * (dest[1] - q[1]) >= 0 else -1
        assert preferred_sense(q, jam, dest) == want
        seen.add(want)
    assert seen == {1, -1}  # (points on either side of the path: both senses)
    # going east with the point to the north-east, clockwise round it passes south of it (+1); with
    # the point to the south-east, counterclockwise passes north of it (-1)
    assert preferred_sense((0, 0), (10, 10), (100, 0)) == 1 and preferred_sense((0, 0), (10, -10), (100, 0)) == -1


def test_an_agent_that_meets_a_jam_point_proposes_its_sense_and_turns_with_it():
    a, pv = _agent(3, at=(0.0, 0.0), jams=[(10.0, 10.0)])
    pv.now = 5.0
    a.on_timer("check")
    want = preferred_sense((0.0, 0.0), (10.0, 10.0), (100.0, 0.0))
    assert pv.turn == want
    assert [r["event"] for r in pv.rows] == ["proposed", "turned"]
    assert a.beacon_fields() == {"proposals": ((5.0, 3, want, 0, 10.0, 10.0),)}
    pv.jams = []  # the encounter ends: the controller has its own choice back
    a.on_timer("check")
    assert pv.turn == 0


def test_the_earliest_proposal_for_an_encounter_wins_and_counts_its_hops():
    a, pv = _agent(1, jams=[])
    _hear(a, 7, {"proposals": ((4.0, 7, -1, 0, 50.0, 0.0),)}, 4.5)
    _hear(a, 2, {"proposals": ((3.0, 2, 1, 2, 55.0, 3.0),)}, 5.0)  # the same encounter, earlier: taken
    _hear(a, 0, {"proposals": ((3.5, 0, -1, 0, 52.0, 0.0),)}, 5.5)  # later than the one held: not
    assert a.held == [(3.0, 2, 1, 3, 55.0, 3.0)]
    _hear(a, 4, {"proposals": ((3.0, 1, -1, 0, 50.0, 1.0),)}, 6.0)  # a tie in time: the lower id wins
    assert a.held == [(3.0, 1, -1, 1, 50.0, 1.0)]
    # a proposal for another encounter (beyond same_encounter_m = 2 x reach) is held beside it
    _hear(a, 5, {"proposals": ((6.0, 5, 1, 0, 200.0, 0.0),)}, 6.5)
    assert len(a.held) == 2
    # meeting the first encounter's point, it turns with the adopted sense, not its own
    pv.jams, pv.at, pv.now = [(51.0, 0.0)], (40.0, -5.0), 7.0
    a.on_timer("check")
    assert pv.turn == -1 and pv.rows[-1]["event"] == "turned" and pv.rows[-1]["proposer"] == 1
    assert not any(r["event"] == "proposed" for r in pv.rows)


def test_expired_proposals_are_forgotten():
    a, pv = _agent(1)
    _hear(a, 7, {"proposals": ((4.0, 7, -1, 0, 50.0, 0.0),)}, 4.5)
    pv.now = 4.0 + 120.0 + 0.1
    assert a.beacon_fields() == {} and a.held == []
    _hear(a, 7, {"proposals": ((4.0, 7, -1, 0, 50.0, 0.0),)}, 200.0)  # heard again, too old: ignored
    assert a.held == []


@pytest.mark.slow
def test_on_fig6_every_agent_turns_with_one_proposal_per_encounter(tmp_path):
    """The co-simulated Fig 6 with the protocol: each encounter's agents all turn with the sense of
    its one proposal, and more than one agent turns with it (the proposal spread)."""
    import cosim

    root = __import__("pathlib").Path(__file__).resolve().parents[2]
    run = cosim.run(root / "experiments/paper/fig6_cosim.toml", tmp_path / "r", progress=False, overrides={
        "controller.movement.turn": "adaptive", "protocols": ["cosim.protocols.agreed_turn:AgreedTurn"],
        "time.duration_s": 120.0})
    t = run.protocol
    turned = t[t.event == "turned"]
    assert len(turned) >= 3
    for _, rows in turned.groupby(["proposer", "t_proposed"]):
        assert rows.sense.nunique() == 1
    first = turned.groupby(["proposer", "t_proposed"]).agent.nunique().max()
    assert first >= 3  # the first encounter's proposal reached several agents
    assert (t[t.event == "adopted"].hops >= 1).all()
