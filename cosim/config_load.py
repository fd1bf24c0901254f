"""Loading an experiment config: TOML -> overrides -> the validated, frozen ``RunConfig``.

``read_toml`` (one ConfigError naming the file for every way a file can be bad, nesting deeper
than MAX_NESTING included), ``apply_overrides`` / ``set_dotted`` (``--set dotted.key=value``,
numbers indexing lists), ``parse_config`` (pydantic errors -> one line per problem naming the
file and the dotted key, with a suggestion for a misspelt key) and ``load_config`` (all three).
The schema is cosim/config.py.
"""

from __future__ import annotations

import difflib
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from .config import ConfigError, RunConfig

__all__ = ["load_config", "parse_config", "given_keys", "apply_overrides", "set_dotted", "read_toml", "config_to_dict",
           "MAX_NESTING"]

#: Deepest nesting of arrays or tables a config may have (the schema needs 4).
MAX_NESTING = 32


def _known_keys(model: type[BaseModel]) -> list[str]:
    return list(model.model_fields)


def _section_model(loc: tuple) -> type[BaseModel] | None:
    """The pydantic model that owns the field at ``loc`` (for suggestions)."""
    model: Any = RunConfig
    for part in loc[:-1]:
        if isinstance(part, int) or model is None:
            return None
        field = model.model_fields.get(part)
        if field is None:
            return None
        ann = field.annotation
        model = ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None
    return model


def _dotted(parts) -> str:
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


def _format_error(source: str, err: dict, given: dict[str, str] | None = None) -> str:
    loc = tuple(err.get("loc", ()))
    # Discriminated unions add the tag to the location; drop it from the key.
    key = _dotted(p for p in loc if p not in ("rect", "disc", "polygon")) or "(top level)"
    kind = err.get("type", "")
    if kind == "extra_forbidden":
        source = _with_override(source, key, given)
        model = _section_model(loc)
        hint = ""
        if model is not None:
            near = difflib.get_close_matches(str(loc[-1]), _known_keys(model), n=1)
            if near:
                hint = f"; did you mean '{near[0]}'?"
            allowed = ", ".join(_known_keys(model))
            return f"{source}: unknown key '{key}'{hint} (allowed here: {allowed})"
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


def parse_config(data: dict, source: str = "<config>", given: dict[str, str] | None = None) -> RunConfig:
    """Validate a dict into a RunConfig; ConfigError lists every problem. ``given`` maps the
    dotted keys that overrides set to how each was given (``given_keys``), so that a problem in an
    overridden value names the override beside the file."""
    try:
        return RunConfig.model_validate(data)
    except ValidationError as exc:
        given = {_dotted(k.split(".")): v for k, v in (given or {}).items()}
        lines = [_format_error(source, e, given) for e in exc.errors()]
        raise ConfigError("\n".join(lines)) from None


def given_keys(overrides) -> dict[str, str]:
    """Each dotted key of ``overrides`` ({"dotted.key": value} or ["dotted.key=value", ...]) and
    how it was given: ``--set dotted.key=value`` or ``overrides['dotted.key']``."""
    if not overrides:
        return {}
    if isinstance(overrides, Mapping):
        return {str(k): f"overrides[{str(k)!r}]" for k in overrides}
    out = {}
    for item in overrides:
        key, _, _ = str(item).partition("=")
        out[key.strip()] = f"--set {item}"
    return out


def _depth(text: str) -> int:
    """How deeply brackets and braces nest in TOML text (strings and comments counted too: an
    over-estimate, which only matters for texts far deeper than any config)."""
    depth = deepest = 0
    for ch in text:
        if ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def _toml_loads(text: str, where: str) -> dict:
    """tomllib.loads, refusing nesting deeper than MAX_NESTING (tomllib recurses per level)."""
    if _depth(text) > MAX_NESTING:
        raise ConfigError(f"{where}: arrays or tables nested deeper than {MAX_NESTING} levels "
                          "(a config needs at most 4)")
    return tomllib.loads(text)


def _parse_value(text: str, where: str = "--set") -> Any:
    """A --set value as TOML (numbers, booleans, arrays, quoted strings), else a bare string."""
    try:
        return _toml_loads(f"v = {text}", where)["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(data: dict, overrides: list[str], source: str = "--set") -> dict:
    """Apply ``dotted.key=value`` overrides to a raw config dict (returns a new dict)."""
    out = copy_data(data)
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"{source}: '{item}' is not of the form dotted.key=value")
        key, _, text = item.partition("=")
        key = key.strip()
        if not key or any(not p for p in key.split(".")):
            raise ConfigError(f"{source}: '{item}' has an empty key; expected dotted.key=value")
        if key.count(".") >= MAX_NESTING:
            raise ConfigError(f"{source}: '{key[:60]}...': a key of more than {MAX_NESTING} parts")
        set_dotted(out, key, _parse_value(text.strip(), f"{source} {key}"), source)
    return out


_ATOMS = (str, int, float, bool, type(None))


def copy_data(x: Any) -> Any:
    """A deep copy of config data (dicts, lists and immutable scalars, as TOML gives them):
    ``copy.deepcopy``'s result, faster (a sweep copies one config per run: the 10,240-run campaign
    expanded in 4.2 s instead of 5.2 s); anything else goes to ``copy.deepcopy``."""
    t = type(x)
    if t is dict:
        return {k: copy_data(v) for k, v in x.items()}
    if t is list:
        return [copy_data(v) for v in x]
    if t in _ATOMS:
        return x
    import copy

    return copy.deepcopy(x)


def set_dotted(data: dict, key: str, value: Any, source: str = "--set") -> None:
    """Set ``data[a][b]...`` for key "a.b...", creating sections; an integer part indexes a list
    ("jamming.areas.0.radius_m")."""
    node: Any = data
    parts = key.split(".")
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        if isinstance(node, list):
            if not re.fullmatch(r"[0-9]+", part) or int(part) >= len(node):
                raise ConfigError(f"{source}: '{key}': '{part}' is not an index of a list of {len(node)}")
            if last:
                node[int(part)] = value
                return
            node = node[int(part)]
            continue
        if not isinstance(node, dict):
            raise ConfigError(f"{source}: '{key}': '{parts[depth - 1]}' is a value, not a section")
        if last:
            node[part] = value
            return
        if node.get(part) is None:
            node[part] = {}
        node = node[part]


def read_toml(path: str | Path) -> dict:
    """Read a TOML file; every failure becomes one ConfigError naming the file."""
    p = Path(path)
    if not p.exists():
        raise ConfigError(f"{p}: no such file")
    if p.is_dir():
        raise ConfigError(f"{p}: is a directory, expected a TOML file")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{p}: cannot be read ({exc.strerror})") from None
    if not raw.strip():
        raise ConfigError(f"{p}: file is empty, expected a TOML experiment config")
    try:
        return _toml_loads(raw.decode("utf-8"), str(p))
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a UTF-8 text file, expected TOML") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML ({exc})") from None


def load_config(path: str | Path, overrides: list[str] | None = None) -> RunConfig:
    """Read, override and validate an experiment config."""
    data = read_toml(path)
    if overrides:
        data = apply_overrides(data, overrides)
    return parse_config(data, source=str(path), given=given_keys(overrides))


def config_to_dict(cfg: RunConfig) -> dict:
    """JSON-ready dict of a resolved config (every default filled in)."""
    return cfg.model_dump(mode="json")
