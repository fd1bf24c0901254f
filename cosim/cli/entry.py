"""The ``cosim`` command's first module: a signal while the command is still starting (importing
numpy, pandas, pyarrow, SimPy and the rest takes about a second) ends it with one line and exit
status 130 instead of a traceback out of an import. Nothing has been written by then."""

# the interpreter's own signal module (built in, already loaded): ``signal`` itself builds its enums
# on import, long enough for a signal to land in it
import _signal as signal
import os


def _interrupted_while_starting(signum, frame):
    os.write(2, b"cosim: error: interrupted while starting; nothing was written\n")
    os._exit(130)


def main() -> None:
    stop = [getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n)]
    old = {s: signal.signal(s, _interrupted_while_starting) for s in stop}
    from cosim.cli.commands import main as cli_main  # the imports happen here

    for s, h in old.items():
        signal.signal(s, h)
    try:
        cli_main()
    finally:
        # the command is done: a signal now must not kill the interpreter while it shuts down
        # (CPython resets a handled SIGINT to the default action at exit: exit status -2)
        for s in old:
            signal.signal(s, signal.SIG_IGN)


if __name__ == "__main__":
    main()
