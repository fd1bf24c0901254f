"""What is installed: every module under the ``cosim`` namespace, so a user's own ``models.py`` or
``analysis.py`` (generic names) cannot shadow cosim's; ``python -m cosim`` is the command."""

from __future__ import annotations

import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
FIG6 = ROOT / "experiments" / "paper" / "fig6.toml"


def _user_folder(tmp_path: pathlib.Path) -> pathlib.Path:
    d = tmp_path / "project"
    d.mkdir()
    (d / "models.py").write_text("raise ImportError('the user models.py was imported')\n")
    (d / "analysis.py").write_text("raise ImportError('the user analysis.py was imported')\n")
    return d


@pytest.mark.slow
def test_a_user_folder_with_models_py_and_analysis_py_breaks_nothing(tmp_path):
    d = _user_folder(tmp_path)
    code = (
        "import importlib, pkgutil, cosim, cosim.models, cosim.analysis\n"
        "names = [m.name for pkg in (cosim, cosim.models, cosim.analysis)\n"
        "         for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.')]\n"
        "names = [n for n in names if not n.endswith('.__main__')]\n"
        "for n in names: importlib.import_module(n)\n"
        "assert 'cosim.models.step' in names and 'cosim.analysis.load' in names, names\n"
        "import sys; assert 'models' not in sys.modules and 'analysis' not in sys.modules\n"
        "from cosim.runs.runner import run_experiment\n"
        "print(len(names))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=d, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert int(r.stdout) > 30
    out = d / "run"
    r = subprocess.run([sys.executable, "-m", "cosim", "run", str(FIG6), "--out", str(out), "--set",
                        "time.duration_s=3", "--no-baseline"], cwd=d, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (out / "metrics.parquet").exists() and (out / "figures" / "metrics.png").exists()


def test_no_module_of_the_repository_imports_the_old_top_level_names():
    import re

    bad = []
    for p in [*ROOT.glob("cosim/**/*.py"), *ROOT.glob("models/*.py"), *ROOT.glob("analysis/*.py"),
              *ROOT.glob("tests/**/*.py"), *ROOT.glob("tools/*.py"), *ROOT.glob("docs/*.md"), ROOT / "README.md"]:
        for k, line in enumerate(p.read_text().splitlines(), 1):
            if re.search(r"^\s*(from|import) (models|analysis)\b", line):
                bad.append(f"{p.relative_to(ROOT)}:{k}: {line.strip()}")
    assert not bad, bad
