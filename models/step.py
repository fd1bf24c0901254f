"""One control step of the paper's controller for many agents at once, over an edge list.

Both engines call ``paper_step``; what differs between them is only what an
agent knows, and that is the input, ``AgentViews``:

- the discrete-time engine (oracle knowledge) lists, for each agent, every
  true neighbour (a_ij >= P_T after jamming) at its true position;
- the co-simulation lists the entries of each agent's own neighbour table
  (positions as the beacons carried them) and the jam points it has learned.

The step (paper eqs. 13 and 20, section IV.C):

    G_i = gain * sum over i's links of rho(r_ij) e_ij      (eq. 13, eq. 10 as printed)
    M_i = f1 V_dest + f2 V_avoid + f3 V_edge                (eq. 20), repeat times
    step_i = (G_i + repeat M_i) h

An agent may be declared isolated when none of its links passes the
isolation test ("a": it has no link at all; "phi": none has phi_ij =
a_ij g_ij >= P_T, with the jamming factors on a link flagged jammed). An
isolated agent backs off: it moves by -reverse_factor times its previous
step instead of the step it computed, and the computed step becomes its
previous step.

The sums run over each agent's links in the order given (``np.bincount``),
which is the order a dense sum over all columns with zeros elsewhere gives,
so the result is bit for bit that of ``models.controllers.gradient``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .channel import ChannelParams, near_field, reception_probability, rho_printed
from .controllers import MovementParams, movement_to

__all__ = ["StepParams", "AgentViews", "Step", "paper_step", "gradient_over_links", "isolated_over_links"]


@dataclass(frozen=True)
class StepParams:
    """Everything the paper's step needs besides the views (units in names; h in s)."""

    channel: ChannelParams
    movement: MovementParams
    h_s: float
    gain: float = 1.0
    direction: str = "paper"  # e_ij = (q_i - q_j)/sqrt(1 + r) ("paper") or unit vectors ("unit")
    repeat: int = 1  # M_i applied this many times per step (authors' code: n - 1)
    movement_start_s: float = 0.0  # M_i acts in steps starting at or after this time
    detection: bool = True
    isolation_test: str = "phi"  # "phi" or "a"
    reverse_factor: float = 1.0
    a_factor: float = 0.5  # a_ij multiplier on a jammed link
    g_factor: float = 0.5  # g_ij multiplier on a jammed link


@dataclass(frozen=True)
class AgentViews:
    """What m agents know at time t, and nothing else. Rows are agents 0..m-1 of the call.

    Own state: ``position`` (m, 2), ``velocity`` (m, 2) (the step being
    flown, per second), ``prev_step`` (m, 2) (the step computed at the last
    tick). Links, one row per (agent, peer) the agent knows of, grouped by
    agent in ascending order: ``link_agent`` (row index), ``link_peer`` (the
    peer's agent id), ``link_position`` (k, 2) where the agent believes the
    peer is, ``link_velocity`` (k, 2) the velocity the peer reported,
    ``link_age_s`` how old that knowledge is, ``link_jammed`` whether the
    link was flagged jammed when the knowledge arrived. Jam knowledge:
    ``nearest_jam`` (m, 2) and ``nearest_jam_distance_m`` (m,) (+inf when
    the agent knows no point within reach of the avoidance and edge terms,
    ``jam_reach_m``), and ``known_jams`` (m,) how many points it knows.
    ``may_isolate`` (m,): the engine's rule for who may be declared isolated.
    """

    t_s: float
    position: np.ndarray
    velocity: np.ndarray
    prev_step: np.ndarray
    link_agent: np.ndarray
    link_peer: np.ndarray
    link_position: np.ndarray
    link_velocity: np.ndarray
    link_age_s: np.ndarray
    link_jammed: np.ndarray
    nearest_jam: np.ndarray
    nearest_jam_distance_m: np.ndarray
    known_jams: np.ndarray
    destination: np.ndarray
    may_isolate: np.ndarray
    jam_reach_m: float = np.inf

    @property
    def m(self) -> int:
        return len(self.position)

    def links_of(self, row: int) -> np.ndarray:
        """Indices into the link arrays of agent ``row``'s links."""
        return np.nonzero(self.link_agent == row)[0]


@dataclass(frozen=True)
class Step:
    """What a step decides for each agent of the views.

    ``computed`` (m, 2): the step the controller computed (becomes the previous
    step); ``taken`` (m, 2): the displacement flown over the next period (the
    back-off for an isolated agent); ``isolated`` (m,): the isolation test fired
    (the engine records a jam point at the agent's position); ``f`` (3, m):
    f1, f2, f3 for the log (zeros before the movement starts).
    """

    computed: np.ndarray
    taken: np.ndarray
    isolated: np.ndarray
    f: np.ndarray = field(default_factory=lambda: np.zeros((3, 0)))


def gradient_over_links(views: AgentViews, p: StepParams) -> np.ndarray:
    """G_i (eq. 13) over each agent's links, shape (m, 2)."""
    m = views.m
    ri = views.link_agent
    q = views.position
    dx = q[ri, 0] - views.link_position[:, 0]
    dy = q[ri, 1] - views.link_position[:, 1]
    r = np.hypot(dx, dy)
    rho = rho_printed(r, p.channel)
    if p.direction == "paper":
        s_ = np.sqrt(1.0 + r)
        ex, ey = dx / s_, dy / s_
    elif p.direction == "unit":
        safe = np.where(r > 0, r, 1.0)
        ex, ey = np.where(r > 0, dx / safe, 0.0), np.where(r > 0, dy / safe, 0.0)
    else:
        raise ValueError(f"direction must be 'paper' or 'unit', not {p.direction!r}")
    z = np.zeros((m, 2))
    if len(ri):
        z[:, 0] = np.bincount(ri, rho * ex, m)
        z[:, 1] = np.bincount(ri, rho * ey, m)
    return p.gain * z


def isolated_over_links(views: AgentViews, p: StepParams) -> np.ndarray:
    """The isolation test of each agent over its links (before ``may_isolate``)."""
    m = views.m
    ri = views.link_agent
    if p.isolation_test == "a":
        linked = np.bincount(ri, minlength=m) > 0
    elif p.isolation_test == "phi":
        q = views.position
        r = np.hypot(q[ri, 0] - views.link_position[:, 0], q[ri, 1] - views.link_position[:, 1])
        jam = views.link_jammed
        a = reception_probability(r, p.channel) * np.where(jam, p.a_factor, 1.0)
        g = near_field(r, p.channel) * np.where(jam, p.g_factor, 1.0)
        linked = np.bincount(ri, (a * g >= p.channel.p_t).astype(float), m) > 0
    else:
        raise ValueError(f"isolation_test must be 'phi' or 'a', not {p.isolation_test!r}")
    return ~linked


def paper_step(views: AgentViews, p: StepParams) -> Step:
    """The paper's controller step for every agent of ``views``."""
    m = views.m
    z = gradient_over_links(views, p)
    f = np.zeros((3, m))
    if views.t_s >= p.movement_start_s - 1e-9 * p.h_s:
        mv, s1, s2, s3 = movement_to(views.position, views.destination, views.nearest_jam,
                                     views.nearest_jam_distance_m, p.movement)
        z = z + p.repeat * mv
        f[:] = s1, s2, s3
    if p.detection:
        iso = views.may_isolate & isolated_over_links(views, p)
    else:
        iso = np.zeros(m, bool)
    computed = z * p.h_s
    taken = np.where(iso[:, None], -p.reverse_factor * views.prev_step, computed)
    return Step(computed=computed, taken=taken, isolated=iso, f=f)
