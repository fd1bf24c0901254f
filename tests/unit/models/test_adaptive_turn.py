"""The adaptive turn: per agent and encounter, the way round the jam point towards the destination,
kept until the encounter ends (no chattering)."""

import numpy as np
import pytest

from cosim.models.controllers import MovementParams, adaptive_turn, movement_to, nearest_points

P = MovementParams(a_m=0.2, b_m=1.0, a_0=0.6, b_0=20.0, b_f=0.0, a_f=1.0, e_f=5.0, turn="adaptive")
DEST = np.array([100.0, 0.0])
JAM = np.array([[50.0, 0.0]])


def signs_along(path, signs=None):
    out = []
    s = np.zeros(1, np.int64) if signs is None else signs
    for q in path:
        q = np.asarray([q], float)
        jam, d0 = nearest_points(q, JAM)
        s = adaptive_turn(q, DEST, jam, d0, P, s)
        out.append(int(s[0]))
    return out


def test_mirror_images_turn_opposite_ways_towards_the_destination():
    q = np.array([[45.0, 3.0], [45.0, -3.0]])
    jam, d0 = nearest_points(q, JAM)
    s = adaptive_turn(q, DEST, jam, d0, P, np.zeros(2, np.int64))
    assert s.tolist() == [-1, 1]  # above the axis: counterclockwise; below: clockwise
    m, *_ = movement_to(q, DEST, jam, d0, P, s)
    # both go round the point on their own side, and forward
    assert m[0, 1] > 0 > m[1, 1] and m[0, 0] > 0 and m[1, 0] > 0
    assert np.allclose(m[0], m[1] * [1, -1])


def test_the_direction_is_kept_for_the_whole_encounter_and_chosen_anew_for_the_next():
    # round the point from above, crossing the axis behind it (where a fresh choice would flip)
    a = np.linspace(np.pi * 0.6, -np.pi * 0.4, 40)
    arc = np.stack([50 + 10 * np.cos(a), 10 * np.sin(a)], 1)
    fresh = [signs_along([q])[0] for q in arc]
    assert len(set(fresh)) == 2  # a choice made afresh at every step would chatter
    kept = signs_along(arc)
    assert len(set(kept)) == 1 and kept[0] != 0
    # out of reach (f2 = f3 = 0): the encounter ends; the next one chooses again
    out = signs_along(list(arc) + [[0.0, 0.0]] + [[45.0, -3.0]])
    assert out[len(arc)] == 0 and out[-1] == 1


def test_fixed_directions_are_unchanged():
    q = np.array([[45.0, 3.0]])
    jam, d0 = nearest_points(q, JAM)
    for turn in ("clockwise", "counterclockwise"):
        p = MovementParams(**{**P.__dict__, "turn": turn})
        m_fixed, *_ = movement_to(q, DEST, jam, d0, p)
        m_sign, *_ = movement_to(q, DEST, jam, d0, p, np.array([1 if turn == "clockwise" else -1]))
        assert np.array_equal(m_fixed, m_sign)


@pytest.mark.slow
def test_fig4_with_the_adaptive_turn_follows_the_edge_and_arrives(tmp_path):
    from cosim.config import load_config
    from cosim.runs.runner import run_experiment
    from tests.conftest import PAPER

    runs = {}
    for turn in ("clockwise", "adaptive"):
        info = run_experiment(load_config(PAPER / "fig4.toml", [f'controller.movement.turn="{turn}"']), tmp_path / turn)
        runs[turn] = info
    assert runs["adaptive"]["stop_rule_first_met_s"] is not None
    assert runs["adaptive"]["final"] != runs["clockwise"]["final"]  # it took another way
