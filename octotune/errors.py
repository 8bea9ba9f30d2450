"""Errors raised on bad input.  The command line prints them without a traceback."""


class InputError(ValueError):
    """Bad input: the message names the file, line or config key and what is wrong."""


def where(path, line=None):
    """Format a location for an error message: ``path`` or ``path:line``."""
    return f"{path}:{line}" if line is not None else f"{path}"
