"""What every command shares: error handling, consoles, output conventions.

Conventions (clig.dev): data to stdout, messages to stderr; ``--json`` for
machines; colour only on a terminal and never with ``NO_COLOR``; exit codes
0 ok, 1 failed (bad input file, fit failed, some files of a batch failed),
2 usage error (bad option or parameter value).
"""

from __future__ import annotations

import contextlib
import functools
import os
import re
import sys
from typing import Any, Callable

import typer

from isocorrect.errors import IsocorrectError

STATE: dict[str, Any] = {"debug": False, "quiet": False, "scrubber": None, "wording": None}


# -- personal data ---------------------------------------------------------------------

def register_inputs(paths) -> None:
    """Input files whose names the guarded streams print in public form
    (:class:`isocorrect.io.privacy.Scrubber`); every path on the command line is
    registered by :func:`guard_streams`, files found in a folder by the command."""
    if STATE["scrubber"] is not None:
        STATE["scrubber"].add(paths)


class _Scrubbed:
    """A text stream that writes every registered input's name in public form (``scrub``
    None: as it is). A failed write to stdout (``/dev/full``, a full disk) is one
    :class:`~isocorrect.errors.InputError` naming ``<stdout>``."""

    def __init__(self, stream, scrubber, name: str | None = None):
        self._stream = stream
        self._scrub = scrubber
        self._name = name

    def write(self, text):
        if self._scrub is not None and isinstance(text, str):
            text = self._scrub(text)
        return self._guard(self._stream.write, text)

    def flush(self):
        return self._guard(self._stream.flush)

    def _guard(self, call, *args):
        try:
            return call(*args)
        except BrokenPipeError:
            raise
        except OSError as exc:
            if self._name is None or args == ("",):  # an empty write probes the stream
                raise
            from isocorrect.io.atomic import os_reason
            from isocorrect.io.write import stdout_failed

            raise stdout_failed(os_reason(exc)) from None

    def __getattr__(self, name):
        return getattr(self._stream, name)


def guard_streams(argv: list[str]):
    """Wrap ``sys.stdout`` and ``sys.stderr`` so that no subject name from a file name
    reaches the terminal unless ``--show-personal`` is on the command line, and a
    failed write to stdout is one error line naming it.

    Returns a function that restores the streams. Binary output through
    ``sys.stdout.buffer`` (corrected data on stdout) carries no file names and is
    not touched.
    """
    scrubber = None
    if "--show-personal" not in argv:
        from isocorrect.io.privacy import Scrubber

        scrubber = Scrubber(a for a in argv if not a.startswith("-"))
    STATE["scrubber"] = scrubber
    saved = sys.stdout, sys.stderr
    sys.stdout = _Scrubbed(sys.stdout, scrubber, "<stdout>")
    sys.stderr = _Scrubbed(sys.stderr, scrubber)

    def restore() -> None:
        sys.stdout, sys.stderr = saved
        STATE["scrubber"] = None

    return restore


def _use_color(stream) -> bool:
    if os.environ.get("NO_COLOR"):
        return False
    return bool(getattr(stream, "isatty", lambda: False)())


def _console(**kwargs):
    """A rich console whose closed output (``| head``) ends the command quietly, exit 0
    (rich's own choice is exit code 1). Text is printed as it is: no rich markup is read
    from it (``pip install 'isocorrect[c3d]'``, a file name with brackets)."""
    from rich.console import Console

    class _Console(Console):
        def on_broken_pipe(self) -> None:
            self.quiet = True
            quiet_broken_pipe()
            raise SystemExit(0)

    return _Console(markup=False, **kwargs)


def err_console():
    """A rich console on stderr (no colour unless a terminal and no NO_COLOR; lines not
    wrapped off a terminal unless COLUMNS is set)."""
    return _console(stderr=True, highlight=False, soft_wrap=_unwrapped(sys.stderr),
                    **_style_options(sys.stderr))


def out_console():
    """A rich console on stdout (lines not wrapped off a terminal unless COLUMNS is set)."""
    return _console(highlight=False, soft_wrap=_unwrapped(sys.stdout),
                    **_style_options(sys.stdout))


def _unwrapped(stream) -> bool:
    """Piped or redirected, with no COLUMNS, lines are never wrapped (a file name stays on one
    line for the next program); on a terminal, or with COLUMNS, they fit the width."""
    tty = bool(getattr(stream, "isatty", lambda: False)())
    return not tty and not os.environ.get("COLUMNS")


def _style_options(stream) -> dict:
    """No escape codes at all (colour, bold, italic) with NO_COLOR or off a terminal."""
    if _use_color(stream):
        return {}
    return {"no_color": True, "color_system": None}


def wide_when_piped(console) -> None:
    """Outside a terminal, lines up to 150 columns (logs keep whole rows) unless
    COLUMNS says otherwise."""
    import os

    if not console.is_terminal and not os.environ.get("COLUMNS"):
        console.width = max(console.width, 150)


def message(text: str) -> None:
    """A line for the user, on stderr (silenced by ``--quiet``)."""
    if not STATE["quiet"]:
        sys.stderr.write(text.rstrip("\n") + "\n")


def fail(exc: BaseException, code: int) -> None:
    """Print one line for ``exc`` on stderr and exit with ``code``."""
    sys.stderr.write(f"error: {exc}\n")
    raise typer.Exit(code)


def quiet_broken_pipe() -> None:
    """The reader of stdout went away (``isocorrect ... -o - | head -1``): point stdout
    at the null device so that nothing more (not even Python's flush at exit) fails,
    like standard tools that stop quietly when their output is closed."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # no real stdout (captured in tests)
        pass


def handle_errors(func: Callable | None = None, *, flags: dict[str, str] | None = None,
                  reword: dict[str, str] | None = None):
    """Turn library errors into one stderr line and an exit code (traceback with --debug).

    Use bare (``@handle_errors``) or with the command's own names for library
    parameters (``@handle_errors(flags={"arm_length_m": "--arm-length-cm"})``): an
    error that carries a ``param`` is worded with the option the user typed
    (:func:`flag_for`); ``reword`` replaces a library hint at an option this command
    does not have by one that holds here. A closed stdout (``BrokenPipeError``, e.g. piped into
    ``head``) ends the command quietly with exit code 0.
    """
    if func is None:
        return lambda f: handle_errors(f, flags=flags, reword=reword)
    known = command_flags(func)

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        saved = STATE["wording"]
        STATE["wording"] = (flags or {}, known, reword or {})
        try:
            return func(*args, **kwargs)
        except typer.Exit:
            raise
        except BrokenPipeError:
            quiet_broken_pipe()
            raise typer.Exit(0)
        except IsocorrectError as exc:
            if STATE["debug"]:
                raise
            fail(error_text(exc, flags or {}, known, reword or {}), exc.exit_code)
        except KeyboardInterrupt:
            sys.stderr.write("interrupted\n")
            raise typer.Exit(130)
        except Exception as exc:  # an isocorrect bug, or an OS error we did not foresee
            if STATE["debug"]:
                raise
            name = type(exc).__name__
            fail(f"{name}: {exc} (run with --debug for the traceback)", 1)
        finally:
            STATE["wording"] = saved

    wrapper.wording = (flags or {}, known, reword or {})
    return wrapper


def command_flags(func: Callable) -> set[str]:
    """Every option name a command function declares (``{"--out", "-o", "--json"...}``)."""
    import inspect

    names: set[str] = set()
    for p in inspect.signature(func).parameters.values():
        decls = getattr(p.default, "param_decls", None) or ()
        names.update(d for d in decls if d.startswith("-"))
    return names


#: Library keywords whose option is not ``--`` + the keyword, on every command that has it.
LIBRARY_OPTIONS = {"columns": "--column", "units": "--unit", "fs_hz": "--fs",
                   "angle_frame": "--angle-frame", "fmt": "--format",
                   "include_personal": "--show-personal"}


def flag_for(param: str, flags: dict, known: set[str]) -> tuple[str | None, float]:
    """The command-line words for library parameter ``param`` on one command, and the
    factor from the library's unit to the option's (100 for ``arm_length_m`` →
    ``--arm-length-cm``).

    ``flags`` (the command's own map: ``{"arm_length_m": ("--arm-length-cm", 100)}`` or
    just a name) first; else the option of :data:`LIBRARY_OPTIONS` or ``--`` + ``param``
    with ``_`` → ``-`` where the command has that option; else ``--set PARAM`` for an
    effect parameter where it has ``--set``; else None (the error is printed as the
    library worded it).
    """
    if param in flags:
        entry = flags[param]
        return (entry, 1.0) if isinstance(entry, str) else (entry[0], float(entry[1]))
    flag = LIBRARY_OPTIONS.get(param) or "--" + param.replace("_", "-")
    if flag in known or not known:
        return flag, 1.0
    if "--set" in known and param not in LIBRARY_OPTIONS:
        return f"--set {param}", 1.0
    return None, 1.0


def _effect_parameters() -> set[str]:
    """The parameter names of every effect known now (the catalogue and loaded plug-ins)."""
    from isocorrect.physics.effects import CATALOGUE

    return {p.name for e in CATALOGUE.values() for p in e.parameters}


def with_options(text: str, flags: dict, known: set[str],
                 params: tuple[str, ...] | None = None) -> str:
    """A library message with each library keyword it concerns (``params``: a
    :class:`~isocorrect.messages.Message`'s or an error's own, else those it names in
    backticks), written ```fs_hz``` in its text, as the command's option (``--fs``); an effect
    parameter (```strap_k_n_per_m```) as ``--set strap_k_n_per_m`` where the command has
    ``--set``; a keyword the command has no option for stays."""
    from isocorrect.messages import KEYWORD, keywords_in

    if params is None:
        params = getattr(text, "params", None)
    concerned = set(keywords_in(text) if params is None else params)
    effect_params: set[str] | None = None

    def option(m: re.Match) -> str:
        nonlocal effect_params
        name = m.group(1)
        if name not in concerned:
            return m.group(0)
        if name not in flags and name not in LIBRARY_OPTIONS and \
                "--" + name.replace("_", "-") not in known:
            if "--set" not in known:
                return m.group(0)
            effect_params = _effect_parameters() if effect_params is None else effect_params
            if name not in effect_params:
                return m.group(0)
        flag, _ = flag_for(name, flags, known)
        return flag or m.group(0)

    return KEYWORD.sub(option, str(text))


def worded(text: str, wording: tuple | None = None) -> str:
    """A library message (a warning, a note, a file's failure) in the words of the command
    that runs: each parameter it names in backticks (```noise_nm```) as that command's
    option (``--noise-nm``, :func:`with_options`), the command's ``reword`` pairs applied.

    Every warning and note the command line prints or returns (stderr, ``--json``, tables,
    the reports it asks for) goes through here. ``wording`` is a command's ``(flags, known
    options, reword)`` (the ``wording`` of a :func:`handle_errors` function); by default
    that of the command running, and outside a command the text is returned as it is.
    """
    wording = STATE["wording"] if wording is None else wording
    if wording is None:
        return text
    flags, known, reword = wording
    return with_options(reworded(text, reword), flags, known,
                        params=getattr(text, "params", None))


#: The keys of a library record whose text (a string or a list of strings) is a message
#: that may name parameters (worded by :func:`worded_record`).
MESSAGE_KEYS = ("warnings", "notes", "problems", "bounds_scope", "noise_source", "reason")


#: The keys of a library record that hold a list of messages, and the key ``--json`` gives
#: their codes under (docs/messages.md).
CODE_KEYS = {"warnings": "warning_codes", "notes": "note_codes", "problems": "problem_codes"}


def worded_record(record):
    """A copy of a library record (dicts and lists, as ``--json`` prints it) with every
    message in it (:data:`MESSAGE_KEYS`) :func:`worded`, each list of messages followed by
    their codes (:data:`CODE_KEYS`); ``provenance`` is left as the library wrote it into the
    output files."""
    if isinstance(record, dict):
        out = {}
        for k, v in record.items():
            out[k] = v if k == "provenance" else _worded_value(v) if k in MESSAGE_KEYS \
                else worded_record(v)
            if k in CODE_KEYS and isinstance(v, (list, tuple)) and CODE_KEYS[k] not in record:
                out[CODE_KEYS[k]] = [getattr(m, "code", None) for m in v]
        return out
    if isinstance(record, (list, tuple)):
        return [worded_record(x) for x in record]
    return record


def _worded_value(value):
    if isinstance(value, str):
        return worded(value)
    if isinstance(value, (list, tuple)):
        return [_worded_value(x) for x in value]
    return worded_record(value)


def _value_text(value, factor: float = 1.0) -> str:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return f"{value * factor:g}"
    return str(value) if str(value) else "''"


def reworded(text: str, reword: dict[str, str] | None) -> str:
    """``text`` with each of the command's ``reword`` pairs (old words → new) replaced."""
    for old, new in (reword or {}).items():
        text = text.replace(old, new)
    return text


def error_text(exc: IsocorrectError, flags: dict[str, str], known: set[str],
               reword: dict[str, str] | None = None) -> str:
    """The one line printed for ``exc``: prefixed with the option and value the user typed
    when the error names a library parameter and not already an option; the command's
    ``reword`` pairs (old words → new) applied."""
    text = with_options(reworded(str(exc), reword), flags, known,
                        params=getattr(exc, "params", None))
    param = getattr(exc, "param", None)
    if not param:
        return text
    flag, factor = flag_for(param, flags, known)
    if flag is None or flag.split()[0] in text:
        return text
    if exc.value is None:
        return f"{flag}: {text}"
    sep = "=" if flag.startswith("--set ") else " "
    return f"{flag}{sep}{_value_text(exc.value, factor)}: {text}"


def parse_pairs(items: list[str] | None, flag: str) -> dict[str, str] | None:
    """``["torque=Moment", "time=t"]`` → ``{"torque": "Moment", "time": "t"}`` (None if empty).

    For the repeatable ``--column ROLE=NAME`` and ``--unit ROLE=UNIT`` options.

    Raises
    ------
    UsageError
        For an item without ``=``, naming ``flag``.
    """
    from isocorrect.errors import UsageError

    out: dict[str, str] = {}
    for item in items or []:
        if "=" not in item:
            raise UsageError(f"{flag} {item!r}: expected ROLE=VALUE (e.g. {flag} torque=Moment)")
        key, value = item.split("=", 1)
        out[key.strip()] = value.strip()
    return out or None


def parse_set(items: list[str] | None) -> dict[str, Any]:
    """``["E=0.1", "gravity_model=weigh"]`` → ``{"E": 0.1, "gravity_model": "weigh"}``.

    Values that parse as numbers become floats; checking is the model's job.
    """
    from isocorrect.errors import ParameterError

    out: dict[str, Any] = {}
    for item in items or []:
        if "=" not in item:
            raise ParameterError(f"--set {item!r}: expected NAME=VALUE")
        name, value = item.split("=", 1)
        name, value = name.strip(), value.strip()
        if not name:
            raise ParameterError(f"--set {item!r}: the name is empty")
        try:
            out[name] = float(value)
        except ValueError:
            out[name] = value
    return out


# -- hints ---------------------------------------------------------------------------

def _num(x: float) -> str:
    return f"{x:.4g}"


def apply_hint(model, session: str = "SESSION", out: str | None = None,
               effect_files=()) -> str:
    """How to correct sessions with a model: an ``isocorrect apply`` command line.

    Offset and gravity go through apply's own options (--E, --phi-deg,
    --arm-length-cm, --limb-mass-kg, --limb-com-cm, --gravity), other effects
    through --effects and --set; plug-in effects (not in the catalogue) with the
    --effect-file they came from (``effect_files``; ``FILE.py`` where not known).
    """
    from shlex import quote

    from isocorrect.physics import effects as fx

    p = model.params
    parts = [f"isocorrect apply {session}"]
    if "offset" in model.names:
        parts.append(f"--E {_num(p['E'])} --phi-deg {_num(p['phi_deg'])} "
                     f"--arm-length-cm {_num(p['arm_length_m'] * 100)}")
    else:
        parts.append("--E 0 --phi-deg 0")
    weightless = float(p.get("limb_mass_kg", 0.0)) == 0.0 and \
        not str(p.get("gravity_model", "")).startswith("table")
    if "gravity" in model.names and not weightless:  # a 0 kg limb contributes nothing
        g = "table" if str(p["gravity_model"]).startswith("table") else p["gravity_model"]
        parts.append(f"--limb-mass-kg {_num(p['limb_mass_kg'])} "
                     f"--limb-com-cm {_num(p['limb_com_m'] * 100)} --gravity {g}")
        if p["gravity_model"] == "weigh":
            parts.append(f"--weigh-angle-deg {_num(p['weigh_angle_deg'])}")
    others = [e for e in model.effects if e.name not in ("offset", "gravity")]
    if any(e.name not in fx.CATALOGUE for e in others) or effect_files:
        for f in effect_files or ["FILE.py"]:
            parts.append(f"--effect-file {quote(str(f))}")
    if others:
        parts.append("--effects " + ",".join(e.name for e in others))
        for e in others:
            for par in e.parameters:
                v = float(p[par.name])
                if v != par.default or par.name == "strap_angle_deg":
                    parts.append(f"--set {par.name}={_num(v)}")
    if out:
        parts.append(f"--out {out}")
    return "next: " + " ".join(parts)


@contextlib.contextmanager
def plugin_effects(paths):
    """Effects from ``--effect-file`` files, usable by name like catalogue effects while
    the command runs (workers of a batch, forked meanwhile, inherit them).

    Yields
    ------
    list of Effect
        The loaded effects (empty without files).
    """
    if not paths:
        yield []
        return
    from isocorrect.physics import effects as fx
    from isocorrect.physics.effects.registry import load_effects

    plugins = load_effects(paths)
    saved = dict(fx.CATALOGUE)
    fx.CATALOGUE.update({e.name: type(e) for e in plugins})
    try:
        yield plugins
    finally:
        fx.CATALOGUE.clear()
        fx.CATALOGUE.update(saved)


# -- help --------------------------------------------------------------------------------

#: Words for the value an option takes, where the option names no metavar of its own.
_VALUE_WORDS = {"float": "NUMBER", "int": "INTEGER", "str": "TEXT", "path": "PATH",
                "Path": "PATH", "file": "FILE", "dir": "FOLDER", "bool": "BOOLEAN"}


def _value_word(param, ctx) -> str:
    """``<list[Path]>`` → ``PATH``, ``<float>`` → ``NUMBER``, ``<float,float>`` → ``NUMBER NUMBER``."""
    inner = type(param).display_type(param, ctx).strip("<>")
    if inner.startswith("list[") and inner.endswith("]"):
        inner = inner[5:-1]
    return " ".join(_VALUE_WORDS.get(t, t.upper()) for t in inner.split(","))


def command_class():
    """The class of every isocorrect command: its ``--help`` shows what a value is in
    words (``CM``, ``FILE``, ``NUMBER``), never a Python type such as ``<list[Path]>``."""
    from typer.core import TyperArgument, TyperCommand

    class Command(TyperCommand):
        def parse_args(self, ctx, args):
            for p in self.params:  # a file that cannot be read is the reader's error, exit 1
                info = getattr(getattr(p, "type_descriptor", None), "parameter_info", None)
                if getattr(info, "readable", False):
                    info.readable = False
            return super().parse_args(ctx, args)

        def format_help(self, ctx, formatter):
            for p in self.params:
                if isinstance(p, TyperArgument):
                    p.display_type_rich = lambda ctx: None  # the metavar says it
                elif p.metavar is None and not (p.is_flag or p.count):
                    p.metavar = _value_word(p, ctx)
            return super().format_help(ctx, formatter)

    return Command
