"""``python -m cosim``: the ``cosim`` command."""

try:
    from cosim.cli.entry import main
except KeyboardInterrupt:  # a signal before the entry could install its handler (a busy machine)
    import os

    os.write(2, b"cosim: error: interrupted while starting; nothing was written\n")
    os._exit(130)

main()
