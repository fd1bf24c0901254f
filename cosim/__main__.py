"""``python -m cosim``: the ``cosim`` command."""

from .entry import main

main()
