"""``python -m cosim.cli``: the ``cosim`` command, as the installed script starts it."""

from cosim.cli.entry import main

main()
