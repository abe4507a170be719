"""The package's own exceptions: every bad input raises one of these with a message that names
the offending field and what is allowed."""


class NnsmcError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(NnsmcError, ValueError):
    """A parameter, option or configuration value is invalid (names the field and the allowed range)."""


class NnsmcWarning(UserWarning):
    """Something was ignored on purpose (a line of a file that is not what it should be); the CLI
    prints it as one line `warning: ...`."""
