"""Link state between agents: distances, jamming, attenuated a, g, phi, neighbours.

Pure numpy (geometry and channel of this package), no I/O, no state. One call
computes every link from a set of agents (rows) to all agents at once.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .channel import ChannelParams, near_field, reception_probability, rho_printed
from .geometry import Area, touch_any

__all__ = ["LinkState", "link_state", "pair_links"]


@dataclass(frozen=True)
class LinkState:
    """Links from m agents (rows) to n agents (columns); arrays of shape (m, n).

    r_m: distance; jammed: the segment touches a jamming area; a, g, phi: after
    the jamming factors; neighbor: a >= P_T and not the agent itself; rho: eq.
    (10) as printed where neighbour, else 0.
    """

    r_m: np.ndarray
    jammed: np.ndarray
    a: np.ndarray
    g: np.ndarray
    phi: np.ndarray
    neighbor: np.ndarray
    rho: np.ndarray
    not_self: np.ndarray


def link_state(
    q_rows,
    q_all,
    rows,
    p: ChannelParams,
    areas: Sequence[Area] = (),
    a_factor: float = 0.5,
    g_factor: float = 0.5,
    z_all=None,
) -> LinkState:
    """Link state from agents ``rows`` (positions q_rows, (m, 2)) to all agents q_all (n, 2).

    ``rows`` gives the column index of each row agent, so that the link of an
    agent to itself is never a neighbour. ``z_all`` (n,): the agents' altitudes, for 3-D
    distances and the prisms of areas with an altitude range (None: every distance is 2-D).
    """
    q_rows = np.asarray(q_rows, dtype=float)
    q_all = np.asarray(q_all, dtype=float)
    d = q_rows[:, None, :] - q_all[None, :, :]
    r = np.hypot(d[..., 0], d[..., 1])
    zr = za = None
    if z_all is not None:
        za = np.asarray(z_all, float)[None, :]
        zr = np.asarray(z_all, float)[np.asarray(rows)][:, None]
        r = np.hypot(r, zr - za)
    jammed = touch_any(areas, q_rows[:, None, :], q_all[None, :, :], zr, za) if areas else np.zeros(r.shape, bool)
    a, g, phi = _attenuated(r, jammed, p, bool(areas), a_factor, g_factor)
    not_self = np.ones(r.shape, dtype=bool)
    not_self[np.arange(len(rows)), np.asarray(rows)] = False
    neighbor = (a >= p.p_t) & not_self
    rho = np.where(neighbor, rho_printed(r, p), 0.0)
    return LinkState(r, jammed, a, g, phi, neighbor, rho, not_self)


def pair_links(q, i, j, p: ChannelParams, areas: Sequence[Area] = (), a_factor: float = 0.5, g_factor: float = 0.5,
               z=None):
    """Link quantities for the listed pairs (i[k], j[k]) of positions q (n, 2): (r, jammed, a, g, phi, neighbor).

    The same arithmetic as ``link_state`` element by element, for a sparse set
    of pairs (the recorder passes the pairs a k-d tree found within range); ``z`` as there.
    """
    q = np.asarray(q, dtype=float)
    d = q[i] - q[j]
    r = np.hypot(d[:, 0], d[:, 1])
    zi = zj = None
    if z is not None:
        z = np.asarray(z, float)
        zi, zj = z[i], z[j]
        r = np.hypot(r, zi - zj)
    jammed = touch_any(areas, q[i], q[j], zi, zj) if areas else np.zeros(r.shape, bool)
    a, g, phi = _attenuated(r, jammed, p, bool(areas), a_factor, g_factor)
    return r, jammed, a, g, phi, a >= p.p_t


def _attenuated(r, jammed, p: ChannelParams, any_area: bool, a_factor: float, g_factor: float):
    """a, g and phi of links of length r, with the jamming factors where jammed."""
    a = reception_probability(r, p)
    g = near_field(r, p)
    if any_area:
        a = np.where(jammed, a * a_factor, a)
        g = np.where(jammed, g * g_factor, g)
    return a, g, a * g
