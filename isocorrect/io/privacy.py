"""Personal data in file names: what isocorrect prints and records instead.

Cybex/HUMAC exports are named ``<subject> <time of day> <speed> <reps> <side>
<set>.csv`` (``Doe 10_59_09 AM 60 5 Left 1.csv``): the first words are the
subject's name or initials (renamed exports sometimes carry it at the end,
``10_59_09 AM 60 5 Left 1 Tim.csv``). isocorrect never prints, records or copies
that name unless asked (``--show-personal`` on the command line,
``include_personal=True`` in the library). The rule is applied to any file whose
name follows that pattern, whatever its format, so a renamed or broken export is
covered too. The input is still identified exactly, by its SHA-256, in every
output's provenance. A printed or recorded path that lost its prefix starts its file
name with :data:`SHORTENED` (``… 10_59_09 AM 60 5 Left 1.csv``), so that nobody takes it
for the real path; output files are named without the mark.

Every name an input, an option or an error mentions is learnt by one registry
for the run (:func:`remember`); every :class:`Scrubber` (the guarded terminal
streams, the writers' provenance records) replaces all of them, in plain text
and in JSON's escaped form (``M\\u00fcller``). See docs/guarantees.md.
"""

from __future__ import annotations

import json
import re
import unicodedata
from pathlib import Path
from typing import Any, Iterable

#: A Cybex/HUMAC export's file name (without extension): who, time, speed, reps, side, set.
EXPORT_NAME = re.compile(
    r"^(?P<who>.*?)\s*(?P<h>\d{1,2})_(?P<m>\d{2})_(?P<s>\d{2})\s*(?P<ampm>AM|PM)?"
    r"\s+(?P<speed>\d+(?:\.\d+)?)\s+(?P<reps>\d+)\s+(?P<side>Left|Right)\s+"
    r"(?P<set>\d+)"
    # a name written after the set number instead of in front (a renamed export)
    r"(?P<tail>(?:[\s_-]+(?!copy\b)[^\W\d_][^\s()]*)*)"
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
    stem = p.stem
    m = EXPORT_NAME.match(stem)
    if m and (m["who"].strip() or m["tail"].strip()):
        return (stem[m.end("who"):m.start("tail")].lstrip() + stem[m.end("tail"):]
                + p.suffix)
    return p.name


def personal_prefix(name: str) -> str:
    """The subject's name in an export's file name, in front or at the end ('' if none)."""
    m = EXPORT_NAME.match(Path(name).stem)
    if not m:
        return ""
    return " ".join(w for w in (m["who"].strip(), m["tail"].strip(" _-")) if w)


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
    if public == p.name:
        return s
    if s.endswith(p.name):  # the folders as typed (a URL's '//' kept)
        return s[:len(s) - len(p.name)] + SHORTENED + public
    return str(p.with_name(SHORTENED + public))


#: How the outputs may spell a name: as is, both Unicode normal forms, JSON-escaped
#: (``\u00fc``; ``\\`` for a backslash) with and without ASCII escapes.
_SPELLINGS = (
    lambda t: t,
    lambda t: unicodedata.normalize("NFC", t),
    lambda t: unicodedata.normalize("NFD", t),
    lambda t: json.dumps(t)[1:-1],
    lambda t: json.dumps(unicodedata.normalize("NFD", t))[1:-1],
    lambda t: json.dumps(t, ensure_ascii=False)[1:-1],
)


class Scrubber:
    """Replaces the names of known input files by their public form in any text.

    Parameters
    ----------
    paths : iterable of str or Path, optional
        Input files (more with :meth:`add`). Only names that carry a subject's
        name are kept, so the cost of a call grows with those alone. Every name
        learnt is also learnt by the run's registry (:func:`remember`), and every
        Scrubber replaces the registry's names too.
    """

    def __init__(self, paths: Iterable[str | Path] = (), *, _shared: bool = True):
        self._pairs: dict[str, str] = {}
        self._order: list[str] = []
        self._shared = _shared
        self.add(paths)

    def add(self, paths: Iterable[str | Path]) -> None:
        """Learn more input files."""
        paths = [str(p) for p in paths]
        for s in paths:
            name = Path(s).name
            public = public_file_name(name)
            if public == name:
                continue
            pairs = {s: public_path(s), name: SHORTENED + public,
                     Path(name).stem: SHORTENED + Path(public).stem}
            for old, new in pairs.items():
                for spell in _SPELLINGS:
                    self._pairs.setdefault(spell(old), spell(new))
        self._order = sorted(self._pairs, key=len, reverse=True)  # whole paths first
        if self._shared:
            _RUN.add(paths)

    def __call__(self, text: str) -> str:
        text = self._apply(text)
        return _RUN._apply(text) if self._shared else text

    def _apply(self, text: str) -> str:
        for old in self._order:
            if old in text:
                text = text.replace(old, self._pairs[old])
        return text


#: The names this run has met (inputs, options, files named by errors).
_RUN = Scrubber(_shared=False)


def remember(paths: Iterable[str | Path]) -> None:
    """Learn file names for every scrubber of this run (a reader opening a file, an error
    naming one): a name that reached no command-line list is still never printed."""
    _RUN.add(list(paths))


def forget() -> None:
    """Forget every name :func:`remember` learnt (a new run in the same process)."""
    _RUN._pairs.clear()
    _RUN._order = []


def scrub_record(rec: Any) -> Any:
    """A provenance record (dicts, lists, strings) with every known name in public form."""
    if isinstance(rec, str):
        return _RUN._apply(rec)
    if isinstance(rec, dict):
        return {_RUN._apply(str(k)) if isinstance(k, str) else k: scrub_record(v)
                for k, v in rec.items()}
    if isinstance(rec, (list, tuple)):
        return [scrub_record(v) for v in rec]
    return rec


def scrub(text: str, paths: Iterable[str | Path]) -> str:
    """``text`` with every one of ``paths`` (whole, or its file name) in public form.

    For messages that name input files: errors, warnings, summaries.
    """
    return Scrubber(paths)(text)


__all__ = ["EXPORT_NAME", "SHORTENED", "public_file_name", "personal_prefix", "public_path",
           "Scrubber", "scrub", "remember", "forget", "scrub_record"]
