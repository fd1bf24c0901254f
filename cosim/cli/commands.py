"""The ``cosim`` command line: run, validate, plot, compare, view, sweep, bench, export, list and init.

Bad input (config files, arguments) ends with one line on stderr naming the
file, the key and what is allowed, and exit status 2; ``--debug`` shows the
traceback instead. A run that fails exits 1, an interrupted one 130; both
leave their run folder readable and marked in run.json.
"""

from __future__ import annotations

import signal
import sys

import click

from cosim import __version__
from cosim.cli.bench import bench
from cosim.cli.common import EXIT_USAGE, UsageProblem, fail
from cosim.cli.export import export
from cosim.cli.inspect import compare, plot, validate, view
from cosim.cli.run import run
from cosim.cli.scenarios import init, list_
from cosim.cli.sweep import sweep
from cosim.config import ConfigError
from cosim.recording.signals import STOP_SIGNALS, SignalInterrupt, forget_caught_interrupts


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="cosim")
@click.option("--debug", is_flag=True, help="Show tracebacks instead of one-line errors.")
@click.pass_context
def cli(ctx: click.Context, debug: bool) -> None:
    """cosim: network-plus-mobility co-simulation of UAV swarms under jamming."""
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug


for _command in (run, validate, plot, compare, view, sweep, bench, export, list_, init):
    cli.add_command(_command)


def _interrupt(signum, frame):
    raise SignalInterrupt(signum)


def main(argv: list[str] | None = None) -> None:
    """Entry point: turn every bad-input error into one line and exit status 2, and a signal
    outside a run or sweep (which handle their own) into one line and 130."""
    args = sys.argv[1:] if argv is None else argv
    debug = "--debug" in args
    import warnings

    from cosim.errors import ConfigWarning

    warnings.simplefilter("ignore", ConfigWarning)  # the commands print these lines themselves
    old = {s: signal.signal(s, _interrupt) for s in STOP_SIGNALS}
    try:
        _main(args, debug)
    except SystemExit as exc:
        if exc.code == 130 and argv is None:
            # the command line is ending on a signal: further ones are ignored until the process
            # is gone (restored handlers would let one kill it during shutdown, exit -2)
            for s in old:
                signal.signal(s, signal.SIG_IGN)
            old = {}
            forget_caught_interrupts()
        raise
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _one_line(message: str) -> str:
    """click lists an option's choices one per line ("Choose from:\\n\\tcsv,\\n\\tns2"): one line."""
    return " ".join(part.strip() for part in message.splitlines() if part.strip())


def _main(args: list[str], debug: bool) -> None:
    try:
        cli.main(args=args, prog_name="cosim", standalone_mode=False)
    except click.exceptions.Abort as exc:
        # click turns a KeyboardInterrupt inside a command into Abort (after a new line): a
        # signal while the command ran, said as such
        fail("interrupted" if isinstance(exc.__cause__, KeyboardInterrupt) else "aborted")
        sys.exit(130)
    except KeyboardInterrupt:  # a signal before a command installed its own handling
        fail("interrupted")
        sys.exit(130)
    except click.exceptions.UsageError as exc:
        if debug:
            raise
        hint = (
            f" (see 'cosim {exc.ctx.command.name} --help')"
            if exc.ctx is not None and exc.ctx.command is not None and exc.ctx.command.name != "cli"
            else " (see 'cosim --help')"
        )
        fail(_one_line(exc.format_message()) + hint)
        sys.exit(EXIT_USAGE)
    except click.exceptions.ClickException as exc:
        if debug:
            raise
        fail(exc.format_message())
        sys.exit(EXIT_USAGE)
    except (ConfigError, UsageProblem) as exc:
        if debug:
            raise
        lines = str(exc).splitlines()
        fail(
            lines[0]
            + (f" (and {len(lines) - 1} more problem(s); run 'cosim validate' to list them)" if len(lines) > 1 else "")
        )
        sys.exit(EXIT_USAGE)
