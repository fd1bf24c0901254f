"""The exceptions cosim raises on purpose, on one base.

``CosimError`` is what a caller catches to tell cosim's own refusals from bugs. ``ConfigError``
is bad input (a config, an argument, a file, a run folder that cannot be used): its message is
the one line the command prints, naming the file, the key and what is allowed, and the command
exits with status 2. Imports nothing: every layer may raise these.

Every exception cosim defines derives from ``CosimError``: ``ConfigError`` and its kinds
(``cosim.runs.sweep_file.SweepProblem``, ``cosim.runs.folder_rules.RunFolderProblem``,
``cosim.cli.common.UsageProblem`` derives from CosimError directly), ``cosim.recording.folders.FolderBusy``
(another writer holds a run folder) and ``cosim.analysis.load.DamagedRun`` (a run folder that
cannot be read as it says; also a ValueError). The one exception is
``cosim.recording.signals.SignalInterrupt``: a signal, not an error, and so a KeyboardInterrupt.
"""

__all__ = ["CosimError", "ConfigError", "ConfigWarning"]


class CosimError(Exception):
    """Base of every exception cosim raises on purpose."""


class ConfigError(CosimError):
    """Bad configuration: the message names the file, the key and what is allowed."""


class ConfigWarning(UserWarning):
    """A suspicious but legal config (``cosim.config.warnings``): ``load_config`` and ``cosim.run``
    warn with it, the command line prints the same lines, and run.json keeps them."""
