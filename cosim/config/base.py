"""What every config section shares: the frozen, strict base model and bounded coordinates."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["COORD_LIMIT_M", "Coord", "Point", "_Section"]

#: Coordinates are bounded (100,000 km either way): far beyond any mission, and small enough that
#: squared distances stay finite in every computation.
COORD_LIMIT_M = 1e8
Coord = Annotated[float, Field(ge=-COORD_LIMIT_M, le=COORD_LIMIT_M)]
Point = tuple[Coord, Coord]


class _Section(BaseModel):
    # allow_inf_nan=False: NaN and infinity are rejected in every float field.
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
