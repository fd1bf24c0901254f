"""Where a plug-in's code may come from: a config that names a plug-in (``controller.behaviour =
"module:Name"``) runs that module's code, so cosim imports it only from a place the user trusts:

- cosim's own modules (``cosim.behaviour:PaperBehaviour``);
- a module file (``name.py``) or package folder next to the config file or in the current folder,
  imported from that file (whatever else ``sys.path`` holds);
- an installed package that declares the module in a ``cosim.behaviours`` entry point;
- a module the user allowed by name: ``--allow-module NAME`` on the command line,
  ``allow_modules=[...]`` in Python.

Anything else is refused with one line that says how to allow it. ``cosim validate`` and ``cosim
view`` never import a plug-in: the config's check looks at the name's form only.

The places come from ``trusted(...)``, a context the command line and the Python API open around
a run or a sweep; its default is the current folder and nothing allowed.
"""

from __future__ import annotations

import importlib
import importlib.util
import re
import sys
from collections.abc import Iterable
from contextlib import contextmanager
from pathlib import Path
from types import ModuleType

__all__ = ["ENTRY_POINT_GROUP", "SPEC", "trusted", "import_trusted", "load_object", "trust_state"]

#: the entry-point group an installed package declares its behaviours in
ENTRY_POINT_GROUP = "cosim.behaviours"
#: the form of a plug-in's name: package.module:Name
SPEC = re.compile(r"^[A-Za-z_][\w]*(\.[A-Za-z_][\w]*)*:[A-Za-z_][\w]*(\.[A-Za-z_][\w]*)*$")

_TRUST: dict = {"places": (), "allow": frozenset()}


def trust_state() -> tuple[tuple[Path, ...], frozenset]:
    """(the folders trusted besides the current one, the module names allowed), as set now."""
    return tuple(_TRUST["places"]), frozenset(_TRUST["allow"])


@contextmanager
def trusted(places: Iterable[str | Path] = (), allow: Iterable[str] = ()):
    """Within the block, plug-ins may also come from ``places`` (folders: a config's own) and from the
    modules named in ``allow``."""
    old = dict(_TRUST)
    _TRUST["places"] = (*old["places"], *(Path(p).resolve() for p in places))
    _TRUST["allow"] = frozenset(old["allow"]) | {str(a) for a in allow}
    try:
        yield
    finally:
        _TRUST.clear()
        _TRUST.update(old)


def _entry_point_modules() -> set[str]:
    from importlib.metadata import entry_points

    return {ep.value.split(":")[0].split(".")[0] for ep in entry_points(group=ENTRY_POINT_GROUP)}


def _local_file(top: str) -> Path | None:
    for folder in (*_TRUST["places"], Path.cwd().resolve()):
        for p in (folder / f"{top}.py", folder / top / "__init__.py"):
            if p.is_file():
                return p
    return None


def import_trusted(module: str) -> ModuleType:
    """Import ``module`` if it comes from a trusted place; ValueError with the way to allow it
    otherwise (or with the import's own error)."""
    top = module.split(".")[0]
    if top != "cosim" and top not in _TRUST["allow"] and module not in _TRUST["allow"]:
        local = _local_file(top)
        if local is not None:
            if top not in sys.modules or Path(getattr(sys.modules[top], "__file__", "") or "").resolve() != local:
                search = [str(local.parent)] if local.name == "__init__.py" else None
                spec = importlib.util.spec_from_file_location(top, local, submodule_search_locations=search)
                mod = importlib.util.module_from_spec(spec)
                sys.modules[top] = mod
                try:
                    spec.loader.exec_module(mod)
                except BaseException:
                    sys.modules.pop(top, None)
                    raise
        elif top not in _entry_point_modules():
            raise ValueError(
                f"module '{module}' is not a file next to the config or in the current folder, nor an installed "
                f"package's '{ENTRY_POINT_GROUP}' entry point, so its code is not run; to run it, pass "
                f"--allow-module {top} (Python: allow_modules=['{top}'])")
    return importlib.import_module(module)


def load_object(spec: str):
    """The object ``"package.module:Name"`` names (Name may be dotted), its module imported from a
    trusted place only; ValueError with the reason otherwise (the module's own error included)."""
    module, _, name = spec.partition(":")
    try:
        mod = import_trusted(module)
    except ValueError:
        raise
    except Exception as exc:  # the user's module may fail in any way on import
        raise ValueError(f"cannot import module '{module}': {type(exc).__name__}: {exc}") from None
    obj = mod
    for part in name.split("."):
        obj = getattr(obj, part, None)
        if obj is None:
            raise ValueError(f"module '{module}' has no '{name}'")
    return obj
