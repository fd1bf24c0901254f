"""``python -m cosim``: the ``cosim`` command."""

from cosim.cli.entry import main

main()
