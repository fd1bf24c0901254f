"""Seeded initial formations: a hexagonal lattice, random in a disc, a line. Pure numpy."""

from __future__ import annotations

import numpy as np

__all__ = ["formation"]


def formation(kind: str, n: int, spacing_m: float, center_m=(0.0, 0.0), radius_m: float | None = None,
              seed: int = 0, jitter_m: float = 0.0, heading_deg: float = 0.0) -> np.ndarray:
    """n start positions (n, 2).

    - ``hex``: the n lattice points nearest the centre of a hexagonal lattice of side ``spacing_m``
      (every agent's nearest neighbours at that distance: at r*, the paper's best link quality);
    - ``disc``: uniform in a disc of ``radius_m`` (default: the hex formation's radius);
    - ``line``: ``spacing_m`` apart along ``heading_deg``, centred;
    then a uniform jitter of +-``jitter_m`` in x and y; ``seed`` seeds both (its own SeedSequence)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(n), ["hex", "disc", "line"].index(kind)]))
    c = np.asarray(center_m, float)
    if kind == "hex":
        k = int(np.ceil(np.sqrt(n))) + 2
        i, j = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1))
        pts = np.stack([i + 0.5 * j, j * np.sqrt(3) / 2], -1).reshape(-1, 2) * spacing_m
        d = np.hypot(pts[:, 0], pts[:, 1])
        pts = pts[np.lexsort((np.arctan2(pts[:, 1], pts[:, 0]), np.round(d, 9)))][:n]
    elif kind == "disc":
        r = radius_m if radius_m is not None else spacing_m * np.sqrt(n * np.sqrt(3) / (2 * np.pi))
        rho = r * np.sqrt(rng.uniform(0, 1, n))
        th = rng.uniform(0, 2 * np.pi, n)
        pts = np.stack([rho * np.cos(th), rho * np.sin(th)], 1)
    elif kind == "line":
        h = np.deg2rad(heading_deg)
        s = (np.arange(n) - (n - 1) / 2) * spacing_m
        pts = np.stack([s * np.cos(h), s * np.sin(h)], 1)
    else:
        raise ValueError(f"formation kind must be hex, disc or line, not {kind!r}")
    if jitter_m > 0:
        pts = pts + rng.uniform(-jitter_m, jitter_m, pts.shape)
    return pts + c
