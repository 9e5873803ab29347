"""Personal data in file names: what isocorrect prints and records instead.

Cybex/HUMAC exports are named ``<subject> <time of day> <speed> <reps> <side>
<set>.csv`` (``Doe 10_59_09 AM 60 5 Left 1.csv``): the first words are the
subject's name or initials. isocorrect never prints, records or copies that
prefix unless asked (``--show-personal`` on the command line,
``include_personal=True`` in the library). The rule is applied to any file whose
name follows that pattern, whatever its format, so a renamed or broken export is
covered too. The input is still identified exactly, by its SHA-256, in every
output's provenance. A printed or recorded path that lost its prefix starts its file
name with :data:`SHORTENED` (``… 10_59_09 AM 60 5 Left 1.csv``), so that nobody takes it
for the real path; output files are named without the mark.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Iterable

#: A Cybex/HUMAC export's file name (without extension): who, time, speed, reps, side, set.
EXPORT_NAME = re.compile(
    r"^(?P<who>.*?)\s*(?P<h>\d{1,2})_(?P<m>\d{2})_(?P<s>\d{2})\s*(?P<ampm>AM|PM)?"
    r"\s+(?P<speed>\d+(?:\.\d+)?)\s+(?P<reps>\d+)\s+(?P<side>Left|Right)\s+"
    r"(?P<set>\d+)"
    # what a copy or a repeated download adds: " (1)", " - Copy", " - Copy (2)", " copy 2"
    r"(?P<copy>\s*(?:\(\d+\)|-\s*copy(?:\s*\(\d+\))?|copy(?:\s*\d+)?))*\s*$", re.I)


#: What stands in the place of a personal prefix left out of a printed or recorded path.
SHORTENED = "… "


def public_file_name(name: str) -> str:
    """A file name without the subject's name in front.

    Parameters
    ----------
    name : str
        A file name (a path's folders are dropped).

    Returns
    -------
    str
        ``"Doe 10_59_09 AM 60 5 Left 1.csv"`` → ``"10_59_09 AM 60 5 Left 1.csv"``;
        names that do not follow the export pattern are returned unchanged.
    """
    p = Path(name)
    m = EXPORT_NAME.match(p.stem)
    if m and m["who"].strip():
        return p.stem[m.end("who"):].lstrip() + p.suffix
    return p.name


def personal_prefix(name: str) -> str:
    """The subject's name in front of an export's file name ('' if none)."""
    m = EXPORT_NAME.match(Path(name).stem)
    return m["who"].strip() if m else ""


def public_path(path: str | Path, include_personal: bool = False) -> str:
    """``path`` as printed and recorded: its folders kept, the file's name public and,
    where a prefix was left out, marked with :data:`SHORTENED`.

    Parameters
    ----------
    path : str or Path
    include_personal : bool
        Keep the name as it is.

    Returns
    -------
    str
    """
    s = str(path)
    if include_personal or s == "-":
        return s
    p = Path(s)
    public = public_file_name(p.name)
    return s if public == p.name else str(p.with_name(SHORTENED + public))


class Scrubber:
    """Replaces the names of known input files by their public form in any text.

    Parameters
    ----------
    paths : iterable of str or Path, optional
        Input files (more with :meth:`add`). Only names that carry a subject's
        name are kept, so the cost of a call grows with those alone.
    """

    def __init__(self, paths: Iterable[str | Path] = ()):
        self._pairs: dict[str, str] = {}
        self._order: list[str] = []
        self.add(paths)

    def add(self, paths: Iterable[str | Path]) -> None:
        """Learn more input files."""
        for path in paths:
            s = str(path)
            name = Path(s).name
            public = public_file_name(name)
            if public != name:
                self._pairs[s] = public_path(s)
                self._pairs[name] = SHORTENED + public
                self._pairs[Path(name).stem] = SHORTENED + Path(public).stem
        self._order = sorted(self._pairs, key=len, reverse=True)  # whole paths first

    def __call__(self, text: str) -> str:
        for old in self._order:
            if old in text:
                text = text.replace(old, self._pairs[old])
        return text


def scrub(text: str, paths: Iterable[str | Path]) -> str:
    """``text`` with every one of ``paths`` (whole, or its file name) in public form.

    For messages that name input files: errors, warnings, summaries.
    """
    return Scrubber(paths)(text)


__all__ = ["EXPORT_NAME", "SHORTENED", "public_file_name", "personal_prefix", "public_path", "Scrubber",
           "scrub"]
