"""Refuse a local sweep started from the unguarded top level of a script.

A local cluster's workers are new interpreters (Python's spawn start method), and each runs the
main script's top level again before it takes work: a ``cosim.sweep`` there, unguarded by ``if
__name__ == "__main__":``, would start a sweep in every worker, which fails deep inside
multiprocessing with a page of tracebacks per worker. ``unguarded_call`` finds that case before
any worker starts: the main module's top-level frame on the call's stack, at a line outside
every module-level ``if __name__ == "__main__":`` block of the script.
"""

from __future__ import annotations

import ast
import os
import sys

__all__ = ["unguarded_call"]


def _is_main_test(node: ast.expr) -> bool:
    """``__name__ == "__main__"`` (either way round)."""
    if not (isinstance(node, ast.Compare) and len(node.ops) == 1 and isinstance(node.ops[0], ast.Eq)):
        return False
    a, b = node.left, node.comparators[0]
    names = [x for x in (a, b) if isinstance(x, ast.Name) and x.id == "__name__"]
    consts = [x for x in (a, b) if isinstance(x, ast.Constant) and x.value == "__main__"]
    return len(names) == 1 and len(consts) == 1


def _guarded_lines(source: str) -> list[tuple[int, int]]:
    """Line ranges of the bodies of the module-level ``if __name__ == "__main__":`` blocks."""
    out = []
    for node in ast.parse(source).body:
        if isinstance(node, ast.If) and _is_main_test(node.test) and node.body:
            out.append((node.body[0].lineno, node.body[-1].end_lineno or node.body[-1].lineno))
    return out


def unguarded_call() -> tuple[str, int] | None:
    """(script, line) when the caller runs at the top level of a main script outside its guard,
    which spawned workers would run again; None otherwise (``python -c``, an interactive session
    or a notebook, ``python -m`` of a package, a guarded call, or a script that cannot be read)."""
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if main is None or not path:
        return None
    name = getattr(getattr(main, "__spec__", None), "name", None)
    if name is not None and (name == "__main__" or name.endswith(".__main__")):
        return None  # a package's __main__ (python -m cosim): spawn does not run it again
    frame = sys._getframe(1)
    while frame is not None and not (frame.f_globals is vars(main) and frame.f_code.co_name == "<module>"):
        frame = frame.f_back
    if frame is None or os.path.abspath(frame.f_code.co_filename) != os.path.abspath(path):
        return None  # (not the script's own code: typed after it ran, ``python -i``)
    line = frame.f_lineno
    try:
        with open(path, encoding="utf-8") as fh:
            ranges = _guarded_lines(fh.read())
    except (OSError, SyntaxError, ValueError):
        return None
    if any(a <= line <= b for a, b in ranges):
        return None
    return path, line
