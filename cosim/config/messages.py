"""Validation errors as one line per problem: the file (and the override that gave the value),
the dotted key and what is allowed, with a suggestion for a misspelt key. Knows no schema: the
model to search for suggestions is passed in."""

from __future__ import annotations

import difflib
import re
from typing import Any

from pydantic import BaseModel, ValidationError

from cosim.errors import ConfigError

__all__ = ["config_error", "format_error", "dotted_key"]


def _known_keys(model: type[BaseModel]) -> list[str]:
    return list(model.model_fields)


def _section_model(root: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """The pydantic model under ``root`` that owns the field at ``loc`` (for suggestions): through
    sections, list items (an index) and tagged unions (the tag pydantic adds: a rect's keys)."""
    import types
    import typing

    cur: Any = root
    for part in loc[:-1]:
        while typing.get_origin(cur) is typing.Annotated:
            cur = typing.get_args(cur)[0]
        if isinstance(part, int):
            args = typing.get_args(cur)
            cur = args[0] if typing.get_origin(cur) in (list, tuple) and args else None
            continue
        if typing.get_origin(cur) in (typing.Union, types.UnionType):  # the member whose kind is the tag
            cur = next((m for m in typing.get_args(cur) if isinstance(m, type) and issubclass(m, BaseModel)
                        and getattr(m.model_fields.get("kind"), "default", None) == part), None)
            continue
        if not (isinstance(cur, type) and issubclass(cur, BaseModel)):
            return None
        field = cur.model_fields.get(part)
        if field is None:
            return None
        cur = field.annotation
    while typing.get_origin(cur) is typing.Annotated:
        cur = typing.get_args(cur)[0]
    return cur if isinstance(cur, type) and issubclass(cur, BaseModel) else None


def dotted_key(parts) -> str:
    """"a.b[0].c" for the parts a, b, 0, c (numbers, or strings of digits, index lists)."""
    out = [f"[{p}]" if isinstance(p, int) or str(p).isdigit() else str(p) for p in parts]
    return ".".join(out).replace(".[", "[")


def _given_by(key: str, given: dict[str, str]) -> str | None:
    """How the value at ``key`` (or a key inside it, or the section holding it) was given, if it was
    an override."""
    for k, label in given.items():
        if key == k or key.startswith((k + ".", k + "[")) or k.startswith((key + ".", key + "[")):
            return label
    return None


def format_error(source: str, err: dict, given: dict[str, str] | None = None,
                 root: type[BaseModel] | None = None) -> str:
    """One line for one pydantic error: the file (and the override that gave the value), the dotted
    key and what is wrong; an unknown key of a section of ``root`` lists the keys allowed there."""
    loc = tuple(err.get("loc", ()))
    # Discriminated unions add the tag to the location; drop it from the key.
    key = dotted_key(p for p in loc if p not in ("rect", "disc", "polygon")) or "(top level)"
    kind = err.get("type", "")
    if kind == "extra_forbidden":
        source = _with_override(source, key, given)
        model = _section_model(root, loc) if root is not None else None
        hint = ""
        if model is not None:
            near = difflib.get_close_matches(str(loc[-1]), _known_keys(model), n=1)
            if near:
                hint = f"; did you mean '{near[0]}'?"
            allowed = ", ".join(_known_keys(model))
            kind = getattr(model.model_fields.get("kind"), "default", None)
            what = f"a {kind} area: " if isinstance(kind, str) and "areas" in key else ""
            return f"{source}: unknown key '{key}'{hint} ({what}allowed here: {allowed})"
        return f"{source}: unknown key '{key}'"
    msg = err.get("msg", "invalid")
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
        # Model-level checks name their field relative to the model: "field: what is wrong".
        m = re.match(r"^([A-Za-z_][\w.\[\]]*): (.*)$", msg, re.S)
        if m:
            key = m.group(1) if key == "(top level)" else f"{key}.{m.group(1)}"
            msg = m.group(2)
    got = err.get("input")
    got_txt = "" if kind == "missing" or isinstance(got, dict) else f" (got {got!r})"
    return f"{_with_override(source, key, given)}: {key}: {msg}{got_txt}"


def _with_override(source: str, key: str, given: dict[str, str] | None) -> str:
    """``source``, and the override that gave the value at ``key`` if one did: the file does not
    hold that value."""
    label = _given_by(key, given) if given else None
    return source if label is None else f"{source}, {label}"


def config_error(exc: ValidationError, root: type[BaseModel], source: str,
                 given: dict[str, str] | None = None) -> ConfigError:
    """One ConfigError listing every problem of ``exc`` (``given``: dotted keys that overrides set,
    each with how it was given, so that a problem in an overridden value names the override)."""
    given = {dotted_key(k.split(".")): v for k, v in (given or {}).items()}
    return ConfigError("\n".join(format_error(source, e, given, root) for e in exc.errors()))
