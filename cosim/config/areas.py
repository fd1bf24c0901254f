"""The jamming areas' config: rect, disc and polygon areas, each with its window and its motion."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from cosim.config.base import Point, _Section

__all__ = ["RectArea", "DiscArea", "PolygonArea", "JammingArea", "JammingConfig"]


class _AreaBase(_Section):
    active_s: Point | None = Field(
        None, description="[start, end) in seconds when the jammer is on; always on if absent"
    )
    velocity_mps: Point | None = Field(None, description="the area moves at this constant velocity (m/s)")
    path_m: list[Point] = Field(
        [], description="or the area moves along these points at speed_mps: its geometry is given where it is at "
        "t = 0, at the first point, and it translates with the path")
    speed_mps: float = Field(0.0, ge=0, description="speed along path_m (m/s)")
    loop: bool = Field(False, description="path_m: back to the first point after the last (else it stays at the last)")
    z_range_m: Point | None = Field(
        None, description="[bottom, top] altitudes of the area (m): a vertical prism; absent: unbounded (every "
        "altitude)")

    @model_validator(mode="after")
    def _window(self):
        if self.active_s is not None and not self.active_s[1] > self.active_s[0]:
            raise ValueError(f"active_s: end must be after start (got {list(self.active_s)})")
        if self.z_range_m is not None and not self.z_range_m[1] > self.z_range_m[0]:
            raise ValueError(f"z_range_m: top must be above bottom (got {list(self.z_range_m)})")
        if self.velocity_mps is not None and self.path_m:
            raise ValueError("velocity_mps: give velocity_mps or path_m, not both")
        if len(self.path_m) >= 2 and self.speed_mps <= 0:
            raise ValueError("speed_mps: an area moving along path_m needs a speed > 0")
        return self

    @property
    def moves(self) -> bool:
        return self.velocity_mps is not None or len(self.path_m) >= 2

    def offsets(self, t) -> np.ndarray:
        """Its displacement from the given geometry at time(s) t: (2,) for a number, (k, 2) for an array."""
        ts = np.atleast_1d(np.asarray(t, float))
        if self.velocity_mps is not None:
            out = ts[:, None] * np.asarray(self.velocity_mps, float)[None, :]
        elif len(self.path_m) >= 2:
            from cosim.models.radio import JammerPath

            path = JammerPath(self.path_m, self.speed_mps, self.loop)
            out = path.at(ts).reshape(-1, 2) - path.pts[0]
        else:
            out = np.zeros((len(ts), 2))
        return out[0] if np.ndim(t) == 0 else out

    def solid(self):
        """The shape, as a vertical prism when ``z_range_m`` bounds it (``cosim.models.geometry.Prism``)."""
        sh = self.shape()
        if self.z_range_m is None:
            return sh
        from cosim.models.geometry import Prism

        return Prism(sh, float(self.z_range_m[0]), float(self.z_range_m[1]))

    def shape_at(self, t: float):
        """The shape where the area is at time t."""
        sh = self.solid()
        if not self.moves:
            return sh
        dx, dy = self.offsets(float(t))
        return sh.shifted(float(dx), float(dy))

    def window(self) -> tuple[float, float]:
        """[start, end) in seconds when the area is on ((-inf, inf) if always)."""
        return (self.active_s[0], self.active_s[1]) if self.active_s else (float("-inf"), float("inf"))

    def shape(self):
        """The area as a ``cosim.models.geometry`` shape (``Rect``, ``Disc`` or ``Polygon``)."""
        raise NotImplementedError


class RectArea(_AreaBase):
    kind: Literal["rect"] = "rect"
    min_m: Point = Field(..., description="lower-left corner (m)")
    max_m: Point = Field(..., description="upper-right corner (m)")

    @model_validator(mode="before")
    @classmethod
    def _from_centre_and_size(cls, data):
        # center_m + size_m is accepted as another way to give min_m / max_m
        if isinstance(data, dict) and ("center_m" in data or "size_m" in data):
            d = dict(data)
            c, s = d.pop("center_m", None), d.pop("size_m", None)
            if c is None or s is None or "min_m" in d or "max_m" in d:
                raise ValueError("center_m: give center_m and size_m together, or min_m and max_m")
            try:
                d["min_m"] = [c[0] - s[0] / 2, c[1] - s[1] / 2]
                d["max_m"] = [c[0] + s[0] / 2, c[1] + s[1] / 2]
            except (TypeError, IndexError, KeyError):
                raise ValueError("center_m: center_m and size_m must be [x, y] pairs of numbers") from None
            return d
        return data

    @model_validator(mode="after")
    def _non_degenerate(self):
        if not (self.max_m[0] > self.min_m[0] and self.max_m[1] > self.min_m[1]):
            raise ValueError(
                f"max_m: must exceed min_m in x and y (got min_m {list(self.min_m)}, max_m {list(self.max_m)})"
            )
        return self

    def shape(self):
        from cosim.models.geometry import Rect

        return Rect(self.min_m[0], self.min_m[1], self.max_m[0], self.max_m[1])


class DiscArea(_AreaBase):
    kind: Literal["disc"] = "disc"
    center_m: Point
    radius_m: float = Field(..., gt=0)

    def shape(self):
        from cosim.models.geometry import Disc

        return Disc(self.center_m[0], self.center_m[1], self.radius_m)


class PolygonArea(_AreaBase):
    kind: Literal["polygon"] = "polygon"
    vertices_m: list[Point] = Field(..., min_length=3)

    def shape(self):
        from cosim.models.geometry import Polygon

        return Polygon(tuple(tuple(v) for v in self.vertices_m))


JammingArea = Annotated[RectArea | DiscArea | PolygonArea, Field(discriminator="kind")]


class JammingConfig(_Section):
    areas: list[JammingArea] = Field(default_factory=list, description="jamming areas")
    a_factor: float = Field(0.5, ge=0, le=1, description="a_ij multiplier on a jammed link")
    g_factor: float = Field(0.5, ge=0, le=1, description="g_ij multiplier on a jammed link")
    known_points_m: list[Point] = Field(
        default_factory=list, description="jam points every agent knows from the start (Figs 3, 4)"
    )
