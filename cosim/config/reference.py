"""The reference of every config key (docs/config.md, ``python -m cosim.config``), walked from the
schema itself (``config_fields``), so that the document cannot fall behind it."""

from __future__ import annotations

import json
import re
import types
import typing
from typing import Literal

from pydantic import BaseModel

from cosim.config.run import RunConfig

__all__ = ["reference_markdown", "config_fields"]


def config_fields(model: type[BaseModel], prefix: str = ""):
    """Every key of a config section, dotted, with its pydantic field: (key, FieldInfo), in schema
    order, the keys of sections (optional ones too) in place of the section."""
    for name, f in model.model_fields.items():
        ann = f.annotation
        key = f"{prefix}{name}"
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            yield from config_fields(ann, key + ".")
            continue
        args = typing.get_args(ann) if typing.get_origin(ann) in (typing.Union, types.UnionType) else ()
        inner = [a for a in args if isinstance(a, type) and issubclass(a, BaseModel)]
        if inner:  # an optional section (absent by default): its keys
            yield from config_fields(inner[0], key + ".")
            continue
        yield key, f


def key_rows(model: type[BaseModel], prefix: str = "") -> list[str]:
    """One table row per key of ``model``: | key | type | default | meaning |."""
    rows = []
    for key, f in config_fields(model, prefix):
        if f.is_required():
            default = "required"
        elif f.default_factory is not None:
            default = "`" + json.dumps(f.default_factory()) + "`"
        else:
            default = "`" + json.dumps(f.default) + "`"
        rows.append(f"| `{key}` | {_type_name(f.annotation)} | {default} | {f.description or ''} |")
    return rows


def _full(ann) -> str:
    """A type written out whole (its parameters too), bounded coordinates as float."""
    text = re.sub(r"(typing\.)?Annotated\[float, FieldInfo\(.*?\]\)\]", "float", str(ann))
    return text.replace("typing.", "")


def _type_name(ann) -> str:
    if typing.get_origin(ann) is Literal:
        return " \\| ".join(f'"{a}"' for a in typing.get_args(ann))
    if typing.get_origin(ann) is typing.Union and any(typing.get_origin(a) is typing.Annotated
                                                      for a in typing.get_args(ann)):
        inner = [typing.get_args(a)[0] if typing.get_origin(a) is typing.Annotated else a for a in typing.get_args(ann)]
        return " \\| ".join("None" if a is type(None) else _full(a) for a in inner)
    if typing.get_origin(ann) is typing.Annotated:  # a point read from a list
        ann = typing.get_args(ann)[0]
        return str(ann).replace("typing.", "") if typing.get_args(ann) and "|" in str(ann) else _type_name(ann)
    text = getattr(ann, "__name__", None) or str(ann)
    text = re.sub(r"Annotated\[(tuple\[[^\]]*\]), BeforeValidator\(.*?\)\]", r"\1", text)
    text = re.sub(r"Annotated\[float, FieldInfo\(.*?\]\)\]", "float", text)  # a bounded coordinate
    return text.replace("typing.", "").replace("|", "\\|")


_TABLE_HEAD = ["| key | type | default | meaning |", "|---|---|---|---|"]

_HEAD = [
    "# Config reference",
    "",
    "Generated from `cosim/config/sections.py` by `python -m cosim.config > docs/config.md`; a test "
    "checks the two agree. Unknown keys are errors; NaN and infinity are rejected everywhere. "
    "Override any key from the command line with `--set dotted.key=value` (the value is read "
    "as TOML; a bare word is a string). A bad value is one line naming the file and the key, and "
    "the `--set` too when it gave the value (`fig6.toml, --set time.duration_s=-1: "
    "time.duration_s: Input should be greater than 0 (got -1)`).",
    "",
    *_TABLE_HEAD,
]

_AREAS = [
    "",
    "## Jamming areas",
    "",
    "Each entry of `jamming.areas` is a table with `kind`, its geometry (metres, closed sets) and "
    "optionally `active_s = [start, end]` (the jammer is on for start <= t < end). "
    "`--set` reaches into lists by index: `--set jamming.areas.0.radius_m=30`. An area moves with "
    "`velocity_mps = [vx, vy]`, or along `path_m = [[x, y], ...]` at `speed_mps` (`loop` to go round): its "
    "geometry is where it is at t = 0 and it translates; every link is judged against the area where it is "
    "at the transmission's time (des) or the step's start (lockstep).",
    "",
    "| kind | keys |",
    "|---|---|",
    "| `rect` | `min_m = [x, y]`, `max_m = [x, y]` (max > min in x and y), or `center_m` and `size_m` |",
    "| `disc` | `center_m = [x, y]`, `radius_m > 0` |",
    "| `polygon` | `vertices_m = [[x, y], ...]` (3 or more, in order) |",
    "",
]

_JAMMERS = [
    "",
    "## Jammers",
    "",
    "Each `[[jammers]]` entry (only with `medium.channel = \"sinr\"`; docs/radio.md) is a table with "
    "these keys; `--set jammers.0.power_dbm=-5` reaches one by index.",
    "",
    *_TABLE_HEAD,
]


def reference_markdown() -> str:
    """Every config key with its type, default and meaning (docs/config.md)."""
    from cosim.config.radio import JammerConfig

    rows = key_rows(RunConfig) + _AREAS + _JAMMERS + key_rows(JammerConfig, "jammers[].")
    return "\n".join(_HEAD + rows) + "\n"
