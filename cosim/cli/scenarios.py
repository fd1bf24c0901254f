"""``cosim list`` and ``cosim init``: the shipped experiment configs (``cosim.experiments``, the
repository's experiments/ folder, installed with the package), shown and copied."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import click

from cosim.cli.common import UsageProblem, writing


def shipped() -> dict[str, Path]:
    """Every shipped config as {"folder/name": path}, sorted."""
    import importlib.resources

    root = Path(str(importlib.resources.files("cosim.experiments")))
    return {f"{p.parent.name}/{p.stem}": p for p in sorted(root.glob("*/*.toml"))}


def describe(path: Path) -> str:
    """A config's ``description``, else its first comment line."""
    text = path.read_text()
    m = re.search(r'^description\s*=\s*"([^"]*)"', text, re.M)
    if m:
        return m.group(1)
    m = re.search(r"^#\s*(.+)$", text, re.M)
    return m.group(1).strip() if m else ""


def find(name: str) -> tuple[str, Path]:
    """The shipped config ``name`` ("paper/fig6_cosim", or "fig6_cosim" when only one has it)."""
    every = shipped()
    key = name[:-5] if name.endswith(".toml") else name
    if key in every:
        return key, every[key]
    hits = [k for k in every if k.split("/")[1] == key]
    if len(hits) == 1:
        return hits[0], every[hits[0]]
    if hits:
        raise UsageProblem(f"{name}: in several folders ({', '.join(hits)}); name one")
    raise UsageProblem(f"{name}: no such shipped config; 'cosim list' shows them")


@click.command(name="list")
def list_() -> None:
    """Show the shipped experiment configs (paper figures, radio benches, scenarios, sweeps)."""
    every = shipped()
    width = max(len(k) for k in every)
    for k, p in every.items():
        click.echo(f"{k:<{width}}  {describe(p)}")


@click.command()
@click.argument("name")
@click.argument("folder", type=click.Path(file_okay=False))
def init(name, folder) -> None:
    """Copy the shipped config NAME (see 'cosim list') into FOLDER to edit and run. A sweep comes
    with its base config, its base = pointing at the copy. Existing files are never replaced."""
    key, src = find(name)
    dest = Path(folder)
    copies = [(src, dest / src.name)]
    text = src.read_text()
    m = re.search(r'^base\s*=\s*"([^"]+)"', text, re.M)
    if m:  # a sweep: its base beside it
        base = (src.parent / m.group(1)).resolve()
        copies.append((base, dest / base.name))
        text = text[:m.start(1)] + base.name + text[m.end(1):]
    there = [str(d) for _, d in copies if d.exists()]
    if there:
        raise UsageProblem(f"{', '.join(there)}: exists; cosim init never replaces a file (choose another FOLDER)")
    try:
        dest.mkdir(parents=True, exist_ok=True)
        for s, d in copies[1:]:
            shutil.copyfile(s, d)
        copies[0][1].write_text(text)
    except OSError as exc:
        raise writing(str(dest), exc) from None
    for _, d in copies:
        click.echo(str(d))
