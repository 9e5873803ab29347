"""Warnings and notes as structured objects.

A :class:`Message` is what the library says about a run that is not an error: a warning
(the numbers may be wrong, or less sure than they look), a note (what was assumed or
left out), or a calibration's problem (why its data cannot pin the offset). It *is* its
text, a ``str``, so it prints, joins and serialises as words; and
it carries what a program needs to act on it without reading the words:

- ``code``: a stable identifier (``"noise.not_estimated"``), listed in docs/messages.md;
- ``params``: the library keywords it concerns, the ones its text names in backticks
  (```noise_nm```): the command line turns them into its own options;
- ``value``: the value concerned, if any (a number, a unit, a column name).

:func:`warning`, :func:`note` and :func:`problem` make them; every warning, note and
problem of the library is made by one of them, which ``tests/test_structure.py`` checks.
"""

from __future__ import annotations

import re
from typing import Any, Iterable

#: A library keyword named in a message: ```noise_nm```.
KEYWORD = re.compile(r"`(\w+)`")

#: What a message is: a warning, a note, or a calibration's problem.
KINDS = ("warning", "note", "problem")


def keywords_in(text: str) -> tuple[str, ...]:
    """The library keywords ``text`` names in backticks, in order, each once."""
    return tuple(dict.fromkeys(KEYWORD.findall(text)))


class Message(str):
    """A warning or a note: its text, plus ``kind``, ``code``, ``params`` and ``value``.

    Parameters
    ----------
    text : str
        The words, with each library keyword in backticks (```limb_mass_kg```).
    kind : {"warning", "note", "problem"}
    code : str
        Stable identifier, ``area.what`` (``"reader.unit_assumed"``).
    value : Any, optional
        The value concerned (a number in SI, a unit, a column name).
    params : iterable of str, optional
        The keywords concerned; by default those ``text`` names in backticks.

    Notes
    -----
    Equality, hashing and ordering are those of the text. Operations on the text that
    make a new string (``+``, formatting, ``replace``) give a plain ``str``; use
    :meth:`prefixed` to say which file or step a message is about and keep its fields.
    """

    kind: str
    code: str
    params: tuple[str, ...]
    value: Any

    def __new__(cls, text: str = "", *, kind: str = "warning", code: str = "",
                value: Any = None, params: Iterable[str] | None = None) -> "Message":
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, not {kind!r}")
        self = super().__new__(cls, text)
        self.kind = kind
        self.code = code
        self.value = value
        self.params = keywords_in(text) if params is None else tuple(params)
        return self

    def prefixed(self, prefix: str) -> "Message":
        """The same message after ``prefix`` (``"run.csv: "``), its fields kept."""
        return Message(prefix + str(self), kind=self.kind, code=self.code,
                       value=self.value, params=self.params)

    def to_dict(self) -> dict:
        """The message as a record: ``kind``, ``code``, ``params``, ``value``, ``text``."""
        return {"kind": self.kind, "code": self.code, "params": list(self.params),
                "value": self.value, "text": str(self)}

    def __reduce__(self):
        return (_rebuild, (str(self), self.kind, self.code, self.value, self.params))

    def __repr__(self) -> str:
        return f"Message({str(self)!r}, kind={self.kind!r}, code={self.code!r})"


def _rebuild(text, kind, code, value, params) -> Message:
    return Message(text, kind=kind, code=code, value=value, params=params)


def warning(code: str, text: str, *, value: Any = None,
            params: Iterable[str] | None = None) -> Message:
    """A warning: the numbers may be wrong, or less sure than they look.

    Parameters
    ----------
    code : str
        Stable identifier (docs/messages.md).
    text : str
        The words, library keywords in backticks.
    value, params
        As for :class:`Message`.
    """
    return Message(text, kind="warning", code=code, value=value, params=params)


def note(code: str, text: str, *, value: Any = None,
         params: Iterable[str] | None = None) -> Message:
    """A note: what was assumed, chosen or left out (parameters as for :func:`warning`)."""
    return Message(text, kind="note", code=code, value=value, params=params)


def problem(code: str, text: str, *, value: Any = None,
            params: Iterable[str] | None = None) -> Message:
    """A calibration's problem: why its data cannot pin the offset (as for :func:`warning`)."""
    return Message(text, kind="problem", code=code, value=value, params=params)


def prefixed(prefix: str, messages: Iterable[str]) -> list:
    """Each of ``messages`` after ``prefix``; a :class:`Message` keeps its fields."""
    return [m.prefixed(prefix) if isinstance(m, Message) else prefix + m for m in messages]


def records(messages: Iterable[str]) -> list[dict]:
    """The messages as records (:meth:`Message.to_dict`); a plain string has no code."""
    return [m.to_dict() if isinstance(m, Message) else
            {"kind": None, "code": None, "params": list(keywords_in(m)), "value": None,
             "text": str(m)} for m in messages]
