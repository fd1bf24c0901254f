"""The house's floors: no module imports one of a higher layer.

The layers, lowest first, are ``LAYERS``; a module may import its own layer and those below.
Every import counts, a function's own imports too (they run up a layer as surely as a module's,
only later), except those listed in ``DEFERRED`` with what they would cost at start-up. The
check reads the source (``ast``), so it also sees imports that a test run never reaches.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: lowest first; a module belongs to the first prefix that names it (the longest wins)
LAYERS = [
    ("cosim.models",),
    ("cosim.errors", "cosim"),  # ``cosim`` itself: the version; its API names are imported lazily
    ("cosim.behaviour", "cosim.plugins", "cosim.protocol", "cosim.protocols"),
    ("cosim.config",),
    ("cosim.recording",),
    ("cosim.engines",),
    ("cosim.analysis",),
    ("cosim.runs",),
    ("cosim.api",),
    ("cosim.cli", "cosim.__main__"),
]

#: (importing module, imported module): upward imports allowed inside a function, and why
DEFERRED: dict[tuple[str, str], str] = {}


def _layer(module: str) -> int:
    best, found = -1, None
    for k, names in enumerate(LAYERS):
        for name in names:
            if (module == name or module.startswith(name + ".")) and len(name) > best:
                best, found = len(name), k
    if found is None:
        raise AssertionError(f"{module}: in no layer of tests/test_layers.py")
    return found


def _modules():
    for folder, package in (("cosim", "cosim"), ("models", "cosim.models"), ("analysis", "cosim.analysis")):
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT / folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            yield path, ".".join([package, *parts]), path.name == "__init__.py"


def _imports(path: Path, module: str, is_package: bool):
    """(imported module, line, inside a function) for every import of ``path``."""
    return _imports_of(path, path.stat().st_mtime_ns, module, is_package)


@functools.cache
def _imports_of(path: Path, mtime_ns: int, module: str, is_package: bool) -> tuple:
    return tuple(_read_imports(path, module, is_package))


def _read_imports(path: Path, module: str, is_package: bool):
    tree = ast.parse(path.read_text())
    base = module.split(".") if is_package else module.split(".")[:-1]
    funcs = [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]
    inner = {id(c) for f in funcs for c in ast.walk(f)}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                head = base[: len(base) - (node.level - 1)]
                target = ".".join(head + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            # "from package import module" imports the module
            names = [f"{target}.{a.name}" if _is_module(f"{target}.{a.name}") else target for a in node.names]
        else:
            continue
        for name in names:
            if name == "cosim" or name.startswith("cosim."):
                yield name, node.lineno, id(node) in inner


def _is_module(name: str) -> bool:
    parts = name.split(".")
    if parts[:2] == ["cosim", "models"]:
        p = ROOT / "models" / Path(*parts[2:]) if len(parts) > 2 else ROOT / "models"
    elif parts[:2] == ["cosim", "analysis"]:
        p = ROOT / "analysis" / Path(*parts[2:]) if len(parts) > 2 else ROOT / "analysis"
    else:
        p = ROOT / Path(*parts)
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def upward_imports() -> list[str]:
    bad = []
    for path, module, is_package in _modules():
        mine = _layer(module)
        for target, line, deferred in _imports(path, module, is_package):
            if _layer(target) > mine and not (deferred and (module, target) in DEFERRED):
                where = "inside a function" if deferred else "at module level"
                bad.append(f"{path.relative_to(ROOT)}:{line}: {module} (layer {mine}) imports {target} "
                           f"(layer {_layer(target)}) {where}")
    return bad


def test_no_module_imports_a_higher_layer():
    assert upward_imports() == []


def test_every_deferred_upward_import_is_still_there_and_says_why():
    seen = {(m, t) for p, m, pkg in _modules() for t, _, d in _imports(p, m, pkg) if d}
    for pair, why in DEFERRED.items():
        assert pair in seen, f"{pair}: listed in DEFERRED but no longer imported; remove it"
        assert len(why) > 20, pair


def test_the_check_fails_on_an_import_that_runs_up(tmp_path, monkeypatch):
    """Its power: a config module that imported the CLI (inside a function too) is caught."""
    fake = ROOT / "cosim" / "config" / "_layers_probe.py"
    fake.write_text("def f():\n    from cosim.cli import commands\n")
    try:
        bad = upward_imports()
    finally:
        fake.unlink()
    assert any("_layers_probe.py:2" in b and "cosim.cli.commands" in b for b in bad), bad


@pytest.mark.parametrize("module", ["cosim.engines.des.engine", "cosim.recording.recorder", "cosim.runs.sweep",
                                    "cosim.analysis.load", "cosim.cli.commands", "cosim.models.step"])
def test_every_module_is_in_a_layer(module):
    assert _layer(module) >= 0
