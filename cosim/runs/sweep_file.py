"""Sweep files and their expansion into runs: a grid of dotted keys x seeds over a base config.

A sweep file (TOML) names a base experiment, fixed overrides, a grid and a
number of seeds per grid point:

    name = "smoke"
    base = "../paper/fig6_cosim.toml"      # relative to the sweep file
    seed = 2024                            # the sweep seed
    seeds = 2                              # runs per grid point
    engine = "des"                         # optional
    [set]                                  # applied to every run
    "time.duration_s" = 30
    [grid]                                 # crossed; lists or ranges
    "beacon.period_s" = [0.2, 0.5]
    "medium.latency_s" = { start = 0.0, stop = 0.02, num = 3 }

Run seeds: replicate k of a grid point gets the first word of
``SeedSequence([sweep seed, k, crc32(point as JSON)])``: independent streams,
reproducible, and unchanged when other points are added to the grid.
"""

from __future__ import annotations

import json
import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from itertools import product
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator

from cosim.config import (
    ConfigError,
    _Section,
    apply_any_overrides,
    config_to_dict,
    copy_data,
    folder_name,
    given_keys,
    parse_config,
    read_toml,
    set_dotted,
)
from cosim.config.messages import format_error
from cosim.config.warnings import config_warnings
from cosim.recording.folders import config_sha256

__all__ = ["SweepFile", "RangeSpec", "RunTask", "SweepProblem", "load_sweep", "expand", "iter_tasks", "run_seed",
           "sweep_columns", "point_values", "warning_lines", "MAX_RUNS"]


#: the most runs one sweep may have (each is a task in the client's memory and a folder on disk)
MAX_RUNS = 1_000_000


class SweepProblem(ConfigError):
    """A sweep that cannot go on: its folder, its scheduler, or a changed sweep file on resume."""


class RangeSpec(_Section):
    start: float
    stop: float
    step: float | None = Field(None, gt=0)
    num: int | None = Field(None, ge=1)

    def count(self) -> int:
        """How many values, computed without making them."""
        if (self.step is None) == (self.num is None):
            raise ValueError("give exactly one of step or num")
        if self.num is not None:
            return self.num
        return max(int(math.floor((self.stop - self.start) / self.step + 1e-9)) + 1, 0)

    def values(self) -> list[float]:
        n = self.count()
        if n > MAX_RUNS:
            raise ValueError(f"{n:,} values; a sweep has at most {MAX_RUNS:,} runs")
        if self.num is not None:
            return [float(v) for v in np.linspace(self.start, self.stop, self.num)]
        return [float(self.start + k * self.step) for k in range(n)]


class SweepFile(_Section):
    name: str = Field(..., min_length=1, max_length=200, pattern=r"^[A-Za-z0-9_.-]+$",
                      description="the sweep's folder name: letters, digits, _ . -")
    description: str = Field("", description="free text for the file's reader")

    _name_is_a_folder = field_validator("name")(lambda cls, v: folder_name(v))
    base: str = Field(..., description="experiment config, relative to the sweep file")
    seed: int = Field(0, ge=0, description="the sweep seed")
    seeds: int = Field(1, ge=1, description="runs per grid point")
    engine: str | None = Field(None, pattern="^(lockstep|des)$", description="lockstep or des for every run "
                               "(default: the base config's)")
    set: dict[str, Any] = Field(default_factory=dict, description="overrides applied to every run")
    grid: dict[str, list[Any] | RangeSpec] = Field(default_factory=dict, description="dotted key -> values")
    cases: list[dict[str, Any]] = Field(
        default_factory=list, description="[[cases]]: points whose keys vary together (each a table of dotted "
        "key -> value), crossed with the grid")
    keep: Literal["all", "summary"] = Field(
        "all", description="what each run folder keeps once its summary row is made: every file ('all'), or "
        "only run.json and row.json, its counters and outcome ('summary': for campaigns of many runs)")


@dataclass(frozen=True)
class RunTask:
    """One run of a sweep: what a worker needs, and where the row goes."""

    key: str  # relative run folder, unique
    params: tuple  # ((dotted key, value), ...)
    rep: int
    seed: int
    config: dict  # raw config dict (validated once on the driver)
    out: str  # absolute run folder
    config_sha256: str = ""  # hash of the resolved config (run.json's config_sha256 when it ran)
    keep: str = "all"  # the sweep's keep: "summary" drops the run's tables once its row is made
    #: where a worker may import a plug-in from (the base config's and the sweep file's folders; the
    #: worker's current folder besides) and the modules allowed by name (cosim/plugins.py)
    plugin_places: tuple = ()
    allow_modules: tuple = ()
    #: ((dotted key, value), ...) every run of the sweep has set: its [set] and --set (summary columns)
    fixed: tuple = ()
    #: the config's warnings (cosim.config.warnings), for the first replicate of each grid point
    warnings: tuple = ()


def _render(v: Any) -> str:
    if isinstance(v, float) and v.is_integer():
        return repr(v)
    if isinstance(v, (int, float, str, bool)):
        return str(v).replace("/", "_")
    return json.dumps(v, separators=(",", ":")).replace("/", "_")


#: the longest file name most file systems take (ext4, XFS, APFS, NTFS: 255 bytes)
NAME_MAX = 255


def _check_folder_name(key: str, value, name: str) -> None:
    """A grid value must make a folder name the file system takes: said when the sweep is checked
    (``cosim validate`` too), not by every run of it failing."""
    n = len(name.encode("utf-8", "surrogateescape"))
    if "\0" in name:
        raise ConfigError(f"grid.{key}: the value {value!r} holds a NUL character, which no folder name can hold "
                          "(each grid point is a folder key=value)")
    if n > NAME_MAX:
        raise ConfigError(f"grid.{key}: the value makes a folder name of {n} bytes ({name[:40]}...); file systems "
                          f"take {NAME_MAX} (each grid point is a folder key=value): shorten the value, or put it "
                          "in the base config and vary a shorter key")


def run_seed(sweep_seed: int, rep: int, params: dict) -> int:
    word = zlib.crc32(json.dumps(params, sort_keys=True).encode())
    return int(np.random.SeedSequence([sweep_seed, rep, word]).generate_state(1)[0])


def load_sweep(path) -> tuple[SweepFile, dict, Path]:
    """Read and validate a sweep file, or a sweep given as a dict (its ``base`` relative to the
    current folder); returns (sweep, base config dict, base path)."""
    if isinstance(path, Mapping):
        p, data = Path.cwd() / "<sweep dict>", copy_data(dict(path))
    else:
        p = Path(path)
        data = read_toml(p)
    src = "the sweep dict" if isinstance(path, Mapping) else str(p)
    if "base" not in data and "swarm" in data:
        raise ConfigError(f"{src}: is an experiment config, not a sweep file (a sweep file names its base = "
                          f"\"config.toml\" and a [grid]); run it with 'cosim run {p}'")
    try:
        sw = SweepFile.model_validate(data)
    except ValidationError as exc:
        raise ConfigError("\n".join(format_error(src, e) for e in exc.errors())) from None
    both = sorted({k for case in sw.cases for k in case} & set(sw.grid))
    if both:
        raise ConfigError(f"{src}: cases: {', '.join(both)} also in [grid]; a key varies in one of them")
    for i, case in enumerate(sw.cases):
        if not case:
            raise ConfigError(f"{src}: cases.{i}: an empty case; give each [[cases]] at least one dotted key")
        if set(case) != set(sw.cases[0]):
            raise ConfigError(f"{src}: cases.{i}: keys {sorted(case)}, but cases.0 has {sorted(sw.cases[0])}; every "
                              "case sets the same keys (they vary together)")
    total = sw.seeds * max(1, len(sw.cases))
    for k, spec in sw.grid.items():
        try:
            count = spec.count() if isinstance(spec, RangeSpec) else len(spec)
        except ValueError as exc:
            raise ConfigError(f"{src}: grid.{k}: {exc}") from None
        if not count:
            raise ConfigError(f"{src}: grid.{k}: no values")
        total *= count
        if total > MAX_RUNS:
            break
    if total > MAX_RUNS:
        sizes = " x ".join(([f"{len(sw.cases):,} cases"] if sw.cases else [])
                           + [f"{s.count() if isinstance(s, RangeSpec) else len(s):,}" for s in sw.grid.values()]
                           + [f"{sw.seeds:,} seeds"])
        raise ConfigError(f"{src}: grid: {sizes} is more than {MAX_RUNS:,} runs, the most one sweep may have")
    base = (p.parent / sw.base).resolve()
    if not base.is_file():
        raise ConfigError(f"{src}: base: no such file {base}")
    return sw, read_toml(base), base


def expand(sw: SweepFile, base: dict, base_path: Path, out: Path, overrides=None) -> list[RunTask]:
    """Every run of the sweep, as a list (``iter_tasks`` makes them one at a time)."""
    return list(iter_tasks(sw, base, base_path, out, overrides))


def iter_tasks(sw: SweepFile, base: dict, base_path: Path, out: Path, overrides=None):
    """Every run of the sweep, one at a time, each config validated here (errors name the sweep key).

    Order: the base config, the sweep's ``[set]``, ``overrides`` (``--set`` on the command line:
    a list of "dotted.key=value" or a dict), then the grid point, then engine and seed."""
    overridden = given_keys(overrides)
    if overrides:

        for k in overridden:
            if k in sw.grid or any(k in case for case in sw.cases):
                raise ConfigError(f"--set {k}: is a grid key of this sweep; change the grid instead")
    keys = list(sw.grid)
    values = [spec.values() if isinstance(spec, RangeSpec) else list(spec) for spec in sw.grid.values()]
    # a problem in a value the base file does not hold names what gave it (the later wins)
    given = {**{k: f"the sweep's [set] {k}" for k in sw.set}, **overridden}
    # what every run of the sweep has set (its [set], then --set): summary columns too
    # ("seed" is each run's own, from the sweep seed: a set one is replaced, so it is not a column)
    fixed = {k: v for k, v in {**sw.set, **_override_values(overrides)}.items() if k != "seed"}
    for case, combo in product(sw.cases or [{}], product(*values) if keys else [()]):
        params = {**case, **dict(zip(keys, combo))}
        for rep in range(sw.seeds):
            cfg = copy_data(base)
            # deep copies: a [set] value is one object, and a grid key may write into it
            for k, v in sw.set.items():
                set_dotted(cfg, k, copy_data(v), source=f"{base_path}: set")
            if overrides:
                cfg = apply_any_overrides(cfg, overrides)
            for k, v in params.items():
                set_dotted(cfg, k, copy_data(v), source=f"grid.{k}")
            if sw.engine:
                cfg["engine"] = sw.engine
            seed = run_seed(sw.seed, rep, params)
            cfg["seed"] = seed
            parsed = parse_config(cfg, f"{base_path} with grid point {params}", given)
            resolved = config_to_dict(parsed)
            # (the seed changes none; a key set for every run is deliberate: [set], --set)
            warns = tuple(config_warnings(parsed, given)) if rep == 0 else ()
            names = [f"{k}={_render(v)}" for k, v in params.items()]
            if rep == 0:
                for (k, v), name in zip(params.items(), names):
                    _check_folder_name(k, v, name)
            rel = "/".join(names + [f"seed={seed}"])
            yield RunTask(rel, tuple(params.items()), rep, seed, cfg, str(out / rel), config_sha256(resolved), sw.keep,
                          fixed=tuple((k, v) for k, v in fixed.items() if k not in params), warnings=warns)


def warning_lines(warned, points: int) -> list[str]:
    """The config warnings of the ``warned`` tasks (first replicates, of ``points`` grid points),
    each text once: at how many grid points, and the first of them."""
    seen: dict[str, list] = {}
    for t in warned:
        for w in t.warnings:
            seen.setdefault(w, []).append(t.params)
    out = []
    for w, where in seen.items():
        if points <= 1:
            out.append(w)
            continue
        first = ", ".join(f"{k}={v}" for k, v in where[0]) or "every run"
        out.append(f"at {len(where)} of {points} grid points ({first}{', ...' if len(where) > 1 else ''}): {w}")
    return out


def point_values(sw: SweepFile) -> dict[str, list]:
    """Each key that varies (the cases' keys, then the grid's: the order of a run's folder path)
    and its values, one per case for a case key."""
    cols: dict[str, list] = {k: [case[k] for case in sw.cases] for k in (sw.cases[0] if sw.cases else {})}
    for k, spec in sw.grid.items():
        cols[k] = spec.values() if isinstance(spec, RangeSpec) else list(spec)
    return cols


def sweep_columns(sw: SweepFile, overrides=None) -> dict[str, list]:
    """The summary's parameter columns and the values each takes: the cases' keys, the grid's,
    then what every run set ([set], --set), in that order."""
    cols = point_values(sw)
    for k, v in {**sw.set, **_override_values(overrides)}.items():
        if k != "seed":  # (each run's own: the summary's seed column)
            cols.setdefault(k, [v])
    return cols


def _override_values(overrides) -> dict:
    """--set as {dotted key: value} (a list of "key=value" strings is parsed as the config is)."""
    if not overrides:
        return {}
    if isinstance(overrides, dict):
        return dict(overrides)
    from cosim.config.raw import _parse_value

    out = {}
    for item in overrides:  # (already checked by the expansion that applied them)
        key, _, text = str(item).partition("=")
        out[key.strip()] = _parse_value(text.strip())
    return out
