"""Loading an experiment config: a TOML file, a dict or a config, with overrides, to the
validated, frozen ``RunConfig``. The one ``load_config`` of cosim: the CLI, the Python API and
sweeps all call it."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from cosim.config.messages import config_error
from cosim.config.raw import apply_any_overrides, config_to_dict, given_keys, read_toml
from cosim.config.run import RunConfig
from cosim.errors import ConfigError

__all__ = ["load_config", "parse_config"]


def parse_config(data: dict, source: str = "<config>", given: dict[str, str] | None = None) -> RunConfig:
    """Validate a dict into a RunConfig; ConfigError lists every problem. ``given`` maps the
    dotted keys that overrides set to how each was given (``given_keys``), so that a problem in an
    overridden value names the override beside the file."""
    try:
        return RunConfig.model_validate(data)
    except ValidationError as exc:
        raise config_error(exc, RunConfig, source, given) from None


def load_config(source: str | Path | Mapping | RunConfig,
                overrides: Mapping[str, Any] | Sequence[str] | None = None) -> RunConfig:
    """A validated, frozen config from a TOML file, a dict or a config, with overrides given as
    {"dotted.key": value} or ["dotted.key=value", ...] (as ``--set``). Each suspicious but legal
    set-up is a ``cosim.errors.ConfigWarning`` (``warnings.warn``: a notebook shows it)."""
    given = given_keys(overrides)
    if isinstance(source, RunConfig):
        if not overrides:
            return source
        cfg, where = parse_config(apply_any_overrides(config_to_dict(source), overrides), "<config>", given), "config"
    elif isinstance(source, Mapping):
        cfg, where = parse_config(apply_any_overrides(dict(source), overrides), "<dict>", given), "<dict>"
    else:
        data = read_toml(source)
        if "base" in data and "swarm" not in data:  # (the reverse mistake: cosim.runs.sweep_file.load_sweep)
            raise ConfigError(f"{source}: is a sweep file, not an experiment config (it names a base config "
                              f"and what to vary); run it with 'cosim sweep {source}' or validate it with "
                              f"'cosim validate {source}'")
        data = apply_any_overrides(data, overrides)
        mob = data.get("mobility")
        if isinstance(mob, dict) and isinstance(mob.get("trace_path"), str) and mob["trace_path"] and \
                not Path(mob["trace_path"]).is_absolute():  # relative to the config file
            data["mobility"] = {**mob, "trace_path": str((Path(source).parent / mob["trace_path"]).resolve())}
        cfg, where = parse_config(data, str(source), given), str(source)
    warn_config(cfg, where, stacklevel=3, given=given)
    return cfg


def warn_config(cfg: RunConfig, where: str, stacklevel: int = 2, given=()) -> list[str]:
    """Each line of ``config_warnings(cfg, given)`` as a ConfigWarning naming ``where``; returns them."""
    import warnings

    from cosim.config.warnings import config_warnings
    from cosim.errors import ConfigWarning

    lines = config_warnings(cfg, given)
    for line in lines:
        warnings.warn(f"{where}: {line}", ConfigWarning, stacklevel=stacklevel)
    return lines
