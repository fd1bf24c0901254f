"""What every config section shares: the frozen, strict base model and bounded coordinates."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

__all__ = ["COORD_LIMIT_M", "Coord", "Point", "Point3", "Pair", "_Section"]

#: Coordinates are bounded (100,000 km either way): far beyond any mission, and small enough that
#: squared distances stay finite in every computation.
COORD_LIMIT_M = 1e8
Coord = Annotated[float, Field(ge=-COORD_LIMIT_M, le=COORD_LIMIT_M)]


def _listed(v):
    """TOML and JSON write a point as a list: a list is taken as the tuple it stands for (the one
    conversion the strict base allows)."""
    return tuple(v) if isinstance(v, list) else v


Point = Annotated[tuple[Coord, Coord], BeforeValidator(_listed)]
Point3 = Annotated[tuple[Coord, Coord, Coord], BeforeValidator(_listed)]
Pair = Annotated[tuple[float, float], BeforeValidator(_listed)]


class _Section(BaseModel):
    # allow_inf_nan=False: NaN and infinity are rejected in every float field. strict=True: no
    # silent conversions (true is not 1 s, "yes" is not true, "3" is not 3); an integer is a float.
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, strict=True)
