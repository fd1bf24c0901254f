"""Controllers of the paper (eqs. 13-21), for many agents at once.

Pure numpy, no I/O, no clock, no state: positions in metres, speeds in m/s
(one controller step of h = 1 s turns a speed into metres moved).

- gradient term G_i = gain * sum_j rho(r_ij) e_ij over neighbours (eq. 13),
  with e_ij = (q_i - q_j)/sqrt(1 + r_ij) ("paper", as printed and as the
  authors' code; not a unit vector) or (q_i - q_j)/r_ij ("unit");
- f1 (eq. 15), f2 (eq. 17), f3 (eq. 19) and their vectors (eqs. 14, 16, 18);
- M_i = f1 V_dest + f2 V_avoid + f3 V_edge (eq. 20).

Behaviour at r = 0 (two agents at one point, or an agent on a jam point or
on its destination): every direction vector is defined as the zero vector,
so each term is finite and contributes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = [
    "MovementParams",
    "f1",
    "f2",
    "f3",
    "unit_vectors",
    "turn_vectors",
    "nearest_points",
    "gradient",
    "movement",
    "movement_to",
]

Turn = Literal["clockwise", "counterclockwise"]


@dataclass(frozen=True)
class MovementParams:
    """Movement controller constants (paper symbols; speeds m/s, distances m).

    a_m, b_m: destination speed and slow-down radius (eq. 15);
    a_0, b_0, b_f: avoidance speed, outer and inner radius (eq. 17);
    a_f, e_f: edge-following speed and radius (eq. 19);
    turn: the sign of eqs. (16)/(18): "clockwise" is the upper sign, which the
    authors' code always takes.
    """

    a_m: float = 0.1
    b_m: float = 1.0
    a_0: float = 0.0
    b_0: float = 20.0
    b_f: float = 0.0
    a_f: float = 0.0
    e_f: float = 5.0
    turn: Turn = "clockwise"


def f1(d_m, a_m: float, b_m: float) -> np.ndarray:
    """Eq. (15): a_m beyond b_m, a_m d_m / b_m inside it (m/s)."""
    d = np.asarray(d_m, dtype=float)
    return np.where(d > b_m, a_m, a_m * d / b_m)


def f2(d_0, a_0: float, b_0: float, b_f: float) -> np.ndarray:
    """Eq. (17): a_0 (d_0/(b_f - b_0) + b_0/(b_0 - b_f)) on [b_f, b_0], else 0 (m/s).

    Falls linearly from a_0 at d_0 = b_f to 0 at d_0 = b_0 (continuous at b_0).
    """
    d = np.asarray(d_0, dtype=float)
    inside = (d >= b_f) & (d <= b_0)
    d_in = np.where(inside, d, b_0)  # keeps d = inf (no known jam) out of the arithmetic
    return np.where(inside, a_0 * (d_in / (b_f - b_0) + b_0 / (b_0 - b_f)), 0.0)


def f3(d_0, a_f: float, e_f: float) -> np.ndarray:
    """Eq. (19): a_f when 0 <= d_0 <= e_f, else 0 (m/s)."""
    d = np.asarray(d_0, dtype=float)
    return np.where((d >= 0) & (d <= e_f), a_f, 0.0)


def unit_vectors(v) -> tuple[np.ndarray, np.ndarray]:
    """(v / |v|, |v|) along the last axis; the zero vector maps to zero."""
    v = np.asarray(v, dtype=float)
    n = np.hypot(v[..., 0], v[..., 1])
    safe = np.where(n > 0, n, 1.0)
    return np.where((n > 0)[..., None], v / safe[..., None], 0.0), n


def turn_vectors(q, target, turn: Turn = "clockwise") -> tuple[np.ndarray, np.ndarray]:
    """Eq. (16)/(18): the agent-to-target vector turned by 90 degrees, normalised.

    clockwise (upper sign, the authors' code): [y_t - y_i, -(x_t - x_i)] / d.
    Returns (vectors (m, 2), distances d (m,)).
    """
    w = np.asarray(target, dtype=float) - np.asarray(q, dtype=float)
    if isinstance(turn, np.ndarray):  # a sign per agent: +1 clockwise, -1 counterclockwise
        rot = turn[:, None] * np.stack([w[..., 1], -w[..., 0]], -1)
    elif turn == "clockwise":
        rot = np.stack([w[..., 1], -w[..., 0]], -1)
    elif turn == "counterclockwise":
        rot = np.stack([-w[..., 1], w[..., 0]], -1)
    else:
        raise ValueError(f"turn must be 'clockwise' or 'counterclockwise', not {turn!r}")
    return unit_vectors(rot)


def adaptive_turn(q, dest, jam, d_0, p: MovementParams, signs: np.ndarray) -> np.ndarray:
    """The adaptive turn (controller.movement.turn = "adaptive"): per agent, +1 (clockwise) or -1.

    An encounter starts when a known jam point comes within reach of the avoidance or edge
    term (f2 + f3 > 0): the agent takes the direction round the point whose turn vector points
    towards its destination (clockwise on an exact tie), and keeps it until the encounter ends
    (f2 + f3 = 0 again: ``signs`` becomes 0). ``signs`` (0: no encounter) is the state carried
    from one step to the next; returns the new one."""
    q = np.asarray(q, dtype=float)
    active = (f2(d_0, p.a_0, p.b_0, p.b_f) + f3(d_0, p.a_f, p.e_f)) > 0
    dest = np.asarray(dest, dtype=float)
    v_dest, _ = unit_vectors((dest if dest.ndim == 2 else dest[None, :]) - q)
    v_cw, _ = turn_vectors(q, jam, "clockwise")
    new = np.where((v_cw * v_dest).sum(-1) >= 0, 1, -1)
    return np.where(active, np.where(signs == 0, new, signs), 0).astype(np.int64)


def nearest_points(q, points) -> tuple[np.ndarray, np.ndarray]:
    """For each agent (m, 2), the nearest of ``points`` (k, 2) and its distance.

    Ties go to the first point in the list. With no points, the distance is
    +inf and the returned point is the agent's own position.
    """
    q = np.asarray(q, dtype=float)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) == 0:
        return q.copy(), np.full(q.shape[0], np.inf)
    d = np.hypot(q[:, None, 0] - pts[None, :, 0], q[:, None, 1] - pts[None, :, 1])
    k = np.argmin(d, axis=1)  # argmin returns the first index on ties
    return pts[k], d[np.arange(len(q)), k]


def gradient(q_rows, q_all, rho, gain: float = 1.0, direction: str = "paper") -> np.ndarray:
    """G_i = gain * sum_j rho_ij e_ij for each row agent (eq. 13), shape (m, 2).

    q_rows (m, 2), q_all (n, 2), rho (m, n) already zero for non-neighbours.
    direction "paper": e_ij = (q_i - q_j)/sqrt(1 + r_ij); "unit": (q_i - q_j)/r_ij,
    zero when r_ij = 0.
    """
    d = np.asarray(q_rows, dtype=float)[:, None, :] - np.asarray(q_all, dtype=float)[None, :, :]
    if direction == "paper":
        r = np.hypot(d[..., 0], d[..., 1])
        e = d / np.sqrt(1.0 + r)[..., None]
    elif direction == "unit":
        e, _ = unit_vectors(d)
    else:
        raise ValueError(f"direction must be 'paper' or 'unit', not {direction!r}")
    return gain * (np.asarray(rho, dtype=float)[..., None] * e).sum(axis=1)


def movement(q, dest, jam_points, p: MovementParams):
    """M_i = f1 V_dest + f2 V_avoid + f3 V_edge (eq. 20) for agents q (m, 2).

    d_0 is the distance to the nearest known jam point (first on ties); with
    no known point f2 = f3 = 0. Returns (M (m, 2), f1 (m,), f2 (m,), f3 (m,)).
    """
    q = np.asarray(q, dtype=float)
    jam, d_0 = nearest_points(q, jam_points)
    return movement_to(q, dest, jam, d_0, p)


def movement_to(q, dest, jam, d_0, p: MovementParams, turn=None):
    """As ``movement``, with each agent's nearest known jam point (m, 2) and its distance d_0 (m,)
    already found (agents that know different points; d_0 = inf where none); ``turn``: a sign per
    agent (the adaptive turn) instead of ``p.turn``."""
    q = np.asarray(q, dtype=float)
    dest = np.asarray(dest, dtype=float)
    v_dest, d_m = unit_vectors((dest if dest.ndim == 2 else dest[None, :]) - q)  # one destination, or one per agent
    s1 = f1(d_m, p.a_m, p.b_m)
    v_turn, _ = turn_vectors(q, jam, p.turn if turn is None else np.where(turn == 0, 1, turn))
    s2 = f2(d_0, p.a_0, p.b_0, p.b_f)
    s3 = f3(d_0, p.a_f, p.e_f)
    m = s1[:, None] * v_dest + (s2 + s3)[:, None] * v_turn
    return m, s1, s2, s3
