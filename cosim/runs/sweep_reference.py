"""The reference of sweep files and of summary.parquet's columns (docs/sweeps.md), walked from
``SweepFile`` and ``SUMMARY_MEANINGS``: ``python -m cosim.runs.sweep_reference > docs/sweeps.md``;
tests/test_docs.py checks the two agree."""

from __future__ import annotations

from cosim.runs.outcomes import SUMMARY_COLUMNS, SUMMARY_MEANINGS
from cosim.runs.sweep_file import SweepFile

__all__ = ["reference"]

HEAD = """# Sweeps: the sweep file and summary.parquet

Generated from `cosim/runs/sweep_file.py` and `cosim/runs/outcomes.py` by
`python -m cosim.runs.sweep_reference > docs/sweeps.md`; a test checks the two agree.

A sweep file (TOML) names a base experiment config, overrides for every run, a grid of dotted
config keys and a number of seeds per grid point; `cosim sweep FILE` (or `cosim.sweep(FILE)`)
runs every grid point x seed and writes `OUT/summary.parquet`, one row per run.

```toml
name = "smoke"
base = "../paper/fig6_cosim.toml"      # relative to the sweep file
seed = 2024                            # the sweep seed
seeds = 2                              # runs per grid point
[set]                                  # applied to every run
"time.duration_s" = 300.0
[grid]                                 # every combination (a full product)
"beacon.period_s" = [0.2, 0.25]
"medium.latency_s" = { start = 0.0, stop = 0.02, num = 3 }   # or step = 0.01
```

Keys that vary together (a zip, not a product) are `[[cases]]`, each a table of dotted keys
(every case sets the same keys); the cases are crossed with the grid, and a key is in one of
them:

```toml
[[cases]]                              # 2 cases x 3 grid values x seeds
"beacon.period_s" = 0.2
"receiver.entry_timeout_s" = 0.5
[[cases]]
"beacon.period_s" = 1.0
"receiver.entry_timeout_s" = 2.5
[grid]
"medium.latency_s" = [0.0, 0.01, 0.02]
```

`cosim.sweep` takes the same keys as a dict (`base` then relative to the current folder).
`cosim sweep FILE --set key=value` (or `overrides=`) applies to every run.

Replicate k of a grid point has the seed made from `SeedSequence([sweep seed, k, crc32(point)])`:
reproducible, and unchanged when other points join the grid.

## Keys of a sweep file

| key | type | default | meaning |
|---|---|---|---|
"""

RANGE = """
A grid value is a list, or a range `{start, stop, step}` (start, start + step, ... up to stop)
or `{start, stop, num}` (num values from start to stop, both included).

## summary.parquet: one row per run

The cases' keys and the grid's come first (one column each, named by the dotted key), then
every key the sweep set for all its runs (`[set]`, then `--set`: a list or table as JSON), then:

| column | meaning |
|---|---|
"""


def _type(f) -> str:
    a = f.annotation
    return getattr(a, "__name__", str(a)).replace("typing.", "").replace("|", "\\|")


def reference() -> str:
    rows = []
    for name, f in SweepFile.model_fields.items():
        default = "required" if f.is_required() else f"`{f.get_default(call_default_factory=True)!r}`"
        rows.append(f"| `{name}` | {_type(f)} | {default} | {f.description or ''} |")
    cols = [f"| `{c}` | {SUMMARY_MEANINGS[c]} |" for c in SUMMARY_COLUMNS]
    return HEAD + "\n".join(rows) + "\n" + RANGE + "\n".join(cols) + "\n"


if __name__ == "__main__":
    print(reference(), end="")
