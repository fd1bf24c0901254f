"""What cosim says about a config beyond accepting it: the reference of every key
(docs/config.md, ``python -m cosim.config``) and warnings of suspicious but legal set-ups."""

from __future__ import annotations

import json
import typing
from typing import Literal

import numpy as np
from pydantic import BaseModel

from .config import RunConfig

__all__ = ["reference_markdown", "config_warnings"]


def reference_markdown() -> str:
    """Every config key with its type, default and meaning (docs/config.md)."""
    rows: list[str] = []

    def walk(model: type[BaseModel], prefix: str) -> None:
        for name, f in model.model_fields.items():
            ann = f.annotation
            key = f"{prefix}{name}"
            if isinstance(ann, type) and issubclass(ann, BaseModel):
                walk(ann, key + ".")
                continue
            if f.is_required():
                default = "required"
            elif f.default_factory is not None:
                default = "`" + json_default(f.default_factory()) + "`"
            else:
                default = "`" + json_default(f.default) + "`"
            typ = _type_name(ann)
            rows.append(f"| `{key}` | {typ} | {default} | {f.description or ''} |")

    def json_default(v) -> str:
        return json.dumps(v)

    def _type_name(ann) -> str:
        origin = typing.get_origin(ann)
        if origin is Literal:
            return " \\| ".join(f'"{a}"' for a in typing.get_args(ann))
        text = getattr(ann, "__name__", None) or str(ann)
        return text.replace("typing.", "").replace("|", "\\|")

    walk(RunConfig, "")
    area = [
        "",
        "## Jamming areas",
        "",
        "Each entry of `jamming.areas` is a table with `kind`, its geometry (metres, closed sets) and "
        "optionally `active_s = [start, end]` (the jammer is on for start <= t < end). "
        "`--set` reaches into lists by index: `--set jamming.areas.0.radius_m=30`.",
        "",
        "| kind | keys |",
        "|---|---|",
        "| `rect` | `min_m = [x, y]`, `max_m = [x, y]` (max > min in x and y), or `center_m` and `size_m` |",
        "| `disc` | `center_m = [x, y]`, `radius_m > 0` |",
        "| `polygon` | `vertices_m = [[x, y], ...]` (3 or more, in order) |",
        "",
    ]
    head = [
        "# Config reference",
        "",
        "Generated from `cosim/config.py` by `python -m cosim.config > docs/config.md`; a test "
        "checks the two agree. Unknown keys are errors; NaN and infinity are rejected everywhere. "
        "Override any key from the command line with `--set dotted.key=value` (the value is read "
        "as TOML; a bare word is a string).",
        "",
        "| key | type | default | meaning |",
        "|---|---|---|---|",
    ]
    return "\n".join(head + rows + area)


def config_warnings(cfg: RunConfig) -> list[str]:
    """Suspicious but legal set-ups, as one line each (not errors)."""
    out: list[str] = []
    q = np.asarray(cfg.swarm.positions_m, dtype=float)
    for k, a in enumerate(cfg.jamming.areas):
        if a.active_s is not None and not (a.active_s[0] <= 0.0 < a.active_s[1]):
            continue
        for i in np.nonzero(a.shape().contains(q))[0]:
            out.append(f"swarm.positions_m[{i}]: agent {i} starts inside jamming.areas[{k}]; it has no link from the start")
    i, j = np.triu_indices(len(q), 1)
    for a, b in zip(i, j):
        if np.all(q[a] == q[b]):
            out.append(f"swarm.positions_m[{b}]: agents {a} and {b} start at the same point")
    mv = cfg.controller.movement
    speed = mv.destination_speed_mps * cfg.movement_repeat
    moving_s = max(0.0, cfg.time.duration_s - mv.start_s)
    dist = float(np.hypot(*(q.mean(axis=0) - np.asarray(cfg.destination.position_m))))
    if dist > speed * moving_s + cfg.destination.square_side_m / 2:
        out.append(
            f"controller.movement.destination_speed_mps: the destination is {dist:.1f} m from the swarm's centroid, "
            f"but at {speed:g} m/s for {moving_s:g} s the swarm covers at most {speed * moving_s:.1f} m; "
            "it cannot arrive before time.duration_s"
        )
    if cfg.engine == "des" and cfg.receiver.entry_timeout_s <= cfg.beacon.period_s:
        out.append(
            f"receiver.entry_timeout_s: {cfg.receiver.entry_timeout_s:g} s is not longer than beacon.period_s "
            f"({cfg.beacon.period_s:g} s): one lost beacon empties a table entry"
        )
    return out
