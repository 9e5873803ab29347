"""The options several commands share, each declared once: its name, metavar and help.

A command takes a shared option as its parameter's default (``json_: bool = JSON``);
where the option's meaning depends on the command (what ``--out`` writes, whether
``--arm-length-cm`` is required), a small factory takes that one difference.
Only typer is imported here, so ``isocorrect --help`` stays fast.
"""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any, Callable, List, Optional

import typer

#: The angle-frame presets, as the help names them (isocorrect.io.frames.PRESETS).
FRAME_NAMES = "model, knee, contrex-knee, elbow, ankle"

ANGLE_FRAME = typer.Option(
    None, "--angle-frame", metavar="FRAME",
    help=f"How the file's angle maps to the model frame: a preset ({FRAME_NAMES}) or "
         "'SIGN,ZERO' (e.g. '-1,0' = knee). Default: the file type's own frame.")

COLUMN = typer.Option(
    None, "--column", metavar="ROLE=NAME",
    help="The file's column for a role (time, angle, velocity, torque...), e.g. "
         "--column torque=Moment (repeatable).")

UNIT = typer.Option(
    None, "--unit", metavar="ROLE=UNIT",
    help="Unit for a role, overriding the header, e.g. --unit torque=ft-lb (repeatable).")

JSON = typer.Option(False, "--json", help="Machine-readable output (JSON) on stdout.")

SHOW_PERSONAL = typer.Option(
    False, "--show-personal",
    help="Keep personal data (the subject's name in front of a Cybex export's file name, "
         "a CON-TREX file's session section) in what is printed and written. Without it "
         "they are left out everywhere.")

EFFECT_FILE = typer.Option(
    None, "--effect-file", metavar="FILE.py",
    help="Load user effects from a Python file (repeatable; docs/plugins.md); name them "
         "like catalogue effects.")

CALIBRATION = typer.Option(
    None, "--calibration", metavar="FILE",
    help="Calibration file from 'isocorrect estimate-offset' (E, φ and their covariance).")

FS = typer.Option(None, "--fs", metavar="HZ",
                  help="Sampling rate, Hz, for tables without a time column.")


def limb_mass_kg(detail: str = "") -> Any:
    """``--limb-mass-kg``: the mass of the limb on the pad (``detail``: what it does here)."""
    return typer.Option(None, "--limb-mass-kg", metavar="KG",
                        help="Mass of the limb on the pad (segment + foot), kg."
                             + (f" {detail}" if detail else ""))


LIMB_COM_CM = typer.Option(None, "--limb-com-cm", metavar="CM",
                           help="Joint centre to the limb's centre of mass, cm.")

WEIGH_ANGLE_DEG = typer.Option(
    None, "--weigh-angle-deg", metavar="DEG",
    help="Arm angle at which the ergometer weighed the limb (--gravity weigh), model "
         "frame, deg.")

FORMAT = typer.Option(None, "--format", metavar="csv|parquet",
                      help="Output format (default from the file name's extension).")


def arm_length_cm(required: bool = False, detail: str = "") -> Any:
    """``--arm-length-cm``: the axis-to-pad distance l_e (required where ``required``)."""
    return typer.Option(... if required else None, "--arm-length-cm", metavar="CM",
                        help="Axis-to-pad distance l_e, cm" + (f" ({detail})" if detail else "")
                        + ".")


def out(what: str, *, required: bool = False, metavar: str = "FILE") -> Any:
    """``--out``/``-o``: what the command writes there (``what``, one sentence)."""
    return typer.Option(... if required else None, "--out", "-o", metavar=metavar, help=what)


def set_option(example: str = "strap_k_n_per_m=500") -> Any:
    """``--set NAME=VALUE``: any effect parameter (repeatable)."""
    return typer.Option(None, "--set", metavar="NAME=VALUE",
                        help=f"An effect parameter, e.g. --set {example} (repeatable; "
                             "'isocorrect effects' lists them).")


def gravity(choices: str, default_words: str) -> Any:
    """``--gravity``: what the ergometer did about gravity (the command's choices)."""
    return typer.Option(None, "--gravity", metavar=choices.replace(" ", ""),
                        help="What the ergometer did about gravity: none (the limb's weight "
                             "is in the reading) | perfect (removed exactly) | weigh (weighed "
                             f"at one angle, --weigh-angle-deg){choices_extra(choices)}. "
                             f"Default: {default_words}")


def choices_extra(choices: str) -> str:
    """The words for the ``table`` choice of ``--gravity``, where a command has it."""
    if "table" not in choices:
        return ""
    return (" | table (the file's own per-degree table: removed from the reading of a file "
            "that is not gravity-corrected, C = (R − table)/V, no limb mass needed; a file "
            "corrected by its table keeps R = M − table and needs the limb)")


# -- compare and diagnose: fitting a model to a run with a reference ------------------

RUN_WITH_REFERENCE = typer.Argument(
    ..., metavar="RUN", help="Run file with a reference (e.g. from 'isocorrect simulate').")


def fit_model(default: str | None) -> Any:
    """``--model``/``-m``: the effects fitted (compare: repeatable, a ladder)."""
    return typer.Option(default, "--model", "-m", metavar="EFFECTS",
                        help="The model's effects, e.g. offset+gravity (compare: repeat it "
                             "for a ladder of models; diagnose: the model it starts from).")


FIT_SET = set_option("limb_mass_kg=4")
FREE = typer.Option(None, "--free", metavar="NAME", help="Also fit this parameter (repeatable).")
LADDER = typer.Option(None, "--ladder", metavar="FILE.json", help="Save the model ladder as JSON.")
REPORT = typer.Option(None, "--report", metavar="FOLDER",
                      help="Write PNG figures and report.html into FOLDER.")
BIN_DEG = typer.Option(15.0, "--bin-deg", metavar="DEG",
                       help="Angle bin width of the failure table, deg.")
FIT_ARM_LENGTH_CM = arm_length_cm(detail="default: what a simulated run records, else 40 cm")


#: The options ``compare`` and ``diagnose`` share after their own, in the order their help
#: lists them: (parameter name, type, option).
FIT_RUN_OPTIONS = (
    ("set_", Optional[List[str]], FIT_SET),
    ("arm_length_cm", Optional[float], FIT_ARM_LENGTH_CM),
    ("free", Optional[List[str]], FREE),
    ("effect_file", Optional[List[Path]], EFFECT_FILE),
    ("bin_deg", float, BIN_DEG),
    ("json_", bool, JSON),
    ("ladder", Optional[Path], LADDER),
    ("report", Optional[Path], REPORT),
    ("angle_frame", Optional[str], ANGLE_FRAME),
    ("column", Optional[List[str]], COLUMN),
    ("unit", Optional[List[str]], UNIT),
    ("fs", Optional[float], FS),
)


def shared_options(options: tuple = FIT_RUN_OPTIONS) -> Callable:
    """Give a command function the shared ``options`` after its own parameters.

    The function declares its own options and ``**shared``; typer sees one signature with
    both (``__signature__``), and the function gets the shared values in ``shared``.
    """
    def add(func: Callable) -> Callable:
        sig = inspect.signature(func, eval_str=True)
        own = [p for p in sig.parameters.values() if p.kind is not p.VAR_KEYWORD]
        more = [inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=option,
                                  annotation=kind) for name, kind, option in options]
        func.__signature__ = sig.replace(parameters=own + more)
        return func

    return add
