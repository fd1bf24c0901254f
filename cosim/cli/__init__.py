"""The ``cosim`` command line: one click group (``cosim.cli.commands``) and what starts it.

``entry`` is the installed command's first module (a signal while the imports run is one
line); ``progress`` draws the progress bar on a terminal. This file imports nothing, so that
``entry`` starts before numpy, pandas and the rest are imported.
"""
