"""Exceptions with messages a user can act on.

Every error isocorrect raises for bad input or bad parameters derives from
:class:`IsocorrectError`. Its ``str()`` is one line that names the file and,
where known, the line and column. The command line prints exactly that line
(no traceback unless ``--debug``) and exits with :attr:`IsocorrectError.exit_code`.
"""

from __future__ import annotations

from pathlib import Path

from isocorrect.io.privacy import remember
from isocorrect.messages import keywords_in


class IsocorrectError(Exception):
    """Base class: a problem the user can fix.

    Parameters
    ----------
    message
        What is wrong, in words, and what to do about it.
    path
        The file concerned, if any.
    line, column
        1-based position in that file, if known.
    param
        The library parameter concerned (``"limb_mass_kg"``), if any: the command line
        turns it into the name of its option (``--limb-mass-kg``); the library never names
        command-line options itself.
    value
        The offending value, if any.

    Attributes
    ----------
    params : tuple of str
        Every library parameter the error concerns: ``param`` first, then each keyword
        its message names in backticks (```fs_hz```). The command line names their options.
    """

    exit_code = 1

    def __init__(self, message: str, *, path: str | Path | None = None,
                 line: int | None = None, column: int | str | None = None,
                 param: str | None = None, value=None):
        self.message = message
        self.param = param
        self.value = value
        self.params = tuple(dict.fromkeys([*([param] if param else []),
                                           *keywords_in(message)]))
        self.path = None if path is None else str(path)
        if self.path is not None:
            remember([self.path])  # whoever prints this error scrubs the name
        self.line = line
        self.column = column
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = ""
        if self.path is not None:
            where = self.path
            if self.line is not None:
                where += f":{self.line}"
                if self.column is not None:
                    where += f":{self.column}"
            where += ": "
        return f"{where}{self.message}"


class ParameterError(IsocorrectError, ValueError):
    """A model or command parameter is out of range, not a number, or unknown."""

    exit_code = 2


class UsageError(IsocorrectError):
    """The command was called in a way that cannot work (exit code 2)."""

    exit_code = 2


class InputError(IsocorrectError):
    """An input file cannot be read or does not hold usable data (exit code 1)."""

    exit_code = 1


class FitError(IsocorrectError):
    """A fit did not converge or its result cannot be trusted (exit code 1)."""

    exit_code = 1
