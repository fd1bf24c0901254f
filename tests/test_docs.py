"""The documentation stands alone and says what the code does."""

from __future__ import annotations

import pathlib
import re
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _tracked_text_files():
    r = subprocess.run(["git", "-C", str(ROOT), "ls-files"], capture_output=True, text=True)
    names = r.stdout.split() if r.returncode == 0 else [str(p.relative_to(ROOT)) for p in ROOT.rglob("*")
                                                         if p.is_file() and ".git" not in p.parts]
    for n in names:
        p = ROOT / n
        if p.suffix in {".py", ".md", ".toml", ".txt", ".cfg", ".sh"} or p.name in {"run", "README"}:
            yield p


def test_no_file_refers_outside_the_repository():
    # the forbidden names, spelt so that this file does not hold them itself
    outside = ["../" + "shared", "MODEL" + ".md", "DESIGN" + ".md", "STYLE" + ".md"]
    issue = re.compile(r"\b[Ii]ssue" + r"s? #?\d+|#\d{1,3}\b(?![0-9a-fA-F])")
    bad = []
    for p in _tracked_text_files():
        if not p.is_file():
            continue
        text = p.read_text(errors="replace")
        for k, line in enumerate(text.splitlines(), 1):
            if any(o in line for o in outside) or issue.search(line):
                bad.append(f"{p.relative_to(ROOT)}:{k}: {line.strip()[:100]}")
    assert not bad, "\n".join(bad)


def test_the_models_numbers_are_the_codes():
    from cosim.models.channel import (
        ChannelParams,
        communication_range,
        link_quality,
        optimal_distance,
        quality_interval,
    )

    text = (ROOT / "docs" / "model.md").read_text()
    p = ChannelParams(1e-5, 2.0, 3.0, 5.0, 0.94)
    r_star = optimal_distance(p)
    lo, hi = quality_interval(p)
    for shown, value in ((r"r\* = ([\d.]+) m", r_star), (r"phi\(r\*\) = ([\d.]+)", float(link_quality(r_star, p))),
                         (r"R = r0 \(-ln P_T / beta\)\^\(1/v\) = ([\d.]+) m", communication_range(p)),
                         (r"only for r in \[([\d.]+),", lo), (r"only for r in \[[\d.]+, ([\d.]+)\] m", hi)):
        m = re.search(shown, text)
        assert m, shown
        digits = len(m.group(1).split(".")[1])
        assert round(value, digits) == float(m.group(1)), (shown, value)


def test_every_config_key_the_model_names_exists():
    text = (ROOT / "docs" / "model.md").read_text()
    reference = (ROOT / "docs" / "config.md").read_text()
    keys = set(re.findall(r"`((?:time|channel|controller|jamming|detection|lockstep|destination)\.[a-z_.]+)`", text))
    assert len(keys) > 15
    for k in keys:
        assert f"`{k}`" in reference or f"`{k}." in reference, k  # a key, or a section of keys
    # and the bare movement keys it names inside `controller.movement`
    for k in ("destination_speed_mps", "slowdown_radius_m", "avoid_speed_mps", "avoid_outer_m", "avoid_inner_m",
              "edge_speed_mps", "edge_radius_m"):
        assert f"`controller.movement.{k}`" in reference, k


def test_the_sweep_reference_is_current_and_names_every_summary_column():
    from cosim.runs.outcomes import SUMMARY_COLUMNS, SUMMARY_MEANINGS
    from cosim.runs.sweep_reference import reference

    assert (ROOT / "docs" / "sweeps.md").read_text() == reference()
    assert set(SUMMARY_MEANINGS) == set(SUMMARY_COLUMNS)
    for c in SUMMARY_COLUMNS:
        assert f"| `{c}` |" in reference()
