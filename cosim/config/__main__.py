"""``python -m cosim.config``: the reference of every key (docs/config.md) on stdout."""

from cosim.config.reference import reference_markdown

print(reference_markdown(), end="")
