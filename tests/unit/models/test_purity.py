"""models/ is pure: it imports neither simpy nor cosim (the layout rule: arrows point down)."""

import ast
import pathlib
import subprocess
import sys

MODELS = pathlib.Path(__file__).resolve().parents[3] / "models"


def test_models_source_imports_no_simpy_or_cosim():
    bad = []
    for f in MODELS.rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            bad += [f"{f.name}: {n}" for n in names if n.split(".")[0] in ("simpy", "cosim", "analysis")]
    assert not bad, bad


def test_importing_models_loads_no_simpy_or_cosim():
    code = (
        "import sys, importlib, pkgutil, models\n"
        "for m in pkgutil.iter_modules(models.__path__): importlib.import_module('models.' + m.name)\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('simpy', 'cosim', 'analysis')]\n"
        "print(bad); sys.exit(1 if bad else 0)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=MODELS.parent)
    assert r.returncode == 0, r.stdout + r.stderr
