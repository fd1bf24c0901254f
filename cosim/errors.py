"""The exceptions cosim raises on purpose, on one base.

``CosimError`` is what a caller catches to tell cosim's own refusals from bugs. ``ConfigError``
is bad input (a config, an argument, a file, a run folder that cannot be used): its message is
the one line the command prints, naming the file, the key and what is allowed, and the command
exits with status 2. Imports nothing: every layer may raise these.
"""

__all__ = ["CosimError", "ConfigError"]


class CosimError(Exception):
    """Base of every exception cosim raises on purpose."""


class ConfigError(CosimError):
    """Bad configuration: the message names the file, the key and what is allowed."""
