"""What a batch works on and what it gives back: :class:`Job` (one file to correct and where
its outputs go) and :class:`Outcome` (what happened to it), and the label a job is shown by.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from isocorrect.io.privacy import public_path


@dataclass(frozen=True)
class Job:
    """One file to correct: where it is, where its outputs go."""

    input: Path
    output: Path
    label: str
    tag: str = ""  # the content hash that tells same-named files apart (see plan)
    skip: str = ""  # why a file found in a folder is not corrected (see discover)

    @property
    def outputs(self) -> tuple[Path, Path]:
        return self.output, self.output.with_name(self.output.stem + "_reps.csv")

    def shown(self, include_personal: bool = False) -> str:
        """The label as printed and recorded (:func:`shown_label`), with its tag."""
        label = shown_label(self.label, include_personal)
        return f"{label} [{self.tag}]" if self.tag else label


@dataclass
class Outcome:
    """What happened to one file.

    Attributes
    ----------
    label : str
        The file, relative to the folder it was found in.
    status : {"ok", "skipped", "failed", "interrupted"}
    reason : str
        One line: why it failed or was skipped, or a short result.
    outputs : list of str
    seconds : float
    info : dict
        Short summary for ``ok`` (movements, largest corrected peak...).
    """

    label: str
    status: str
    reason: str = ""
    outputs: list[str] = field(default_factory=list)
    seconds: float = 0.0
    info: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"file": self.label, "status": self.status, "reason": self.reason,
                "outputs": self.outputs, "seconds": round(self.seconds, 4), **self.info}


def shown_label(label: str, include_personal: bool = False) -> str:
    """A job's label as printed and recorded: without the subject's name in front of
    a Cybex/HUMAC export's file name (``cybex/Doe 10_59_09 AM 60 5 Left 1.csv`` →
    ``cybex/10_59_09 AM 60 5 Left 1.csv``) unless ``include_personal``.

    The folders are kept (they are the user's own layout); output files are
    named the same way (:func:`plan`).
    """
    return public_path(label, include_personal)
