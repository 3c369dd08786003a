"""Exceptions that carry a message a user can act on (field, value, expectation)."""

from __future__ import annotations


class UserError(Exception):
    """Base class: a problem with the user's input, printed without a traceback by the CLIs."""


class ConfigError(UserError, ValueError):
    """A configuration value is missing, has the wrong unit, or lies outside its valid range."""


class TrimError(UserError, RuntimeError):
    """The trim equations have no converged solution for the requested flight condition."""


class ConvergenceError(UserError, RuntimeError):
    """An iterative solver did not reach its tolerance (names the solver, condition and residual)."""


class InputRangeError(UserError, ValueError):
    """A numerical argument lies outside the range the model supports."""


class TableError(UserError, ValueError):
    """A Q-SAM table file cannot be used: missing, not HDF5, truncated, foreign, another format version,
    incomplete, or with missing or misshapen datasets (the message names the file and what was expected)."""


def one_line_warnings(prog: str) -> None:
    """Show every warning as one line on stderr, ``PROG: warning: MESSAGE`` (the CLIs' ``main``), instead of
    Python's two lines with the file name and the source line of the code that warned."""
    import sys
    import warnings

    def show(message, category, filename, lineno, file=None, line=None):
        try:
            print(f"{prog}: warning: {message}", file=file or sys.stderr)
        except (OSError, ValueError):  # stderr closed
            pass

    warnings.showwarning = show
