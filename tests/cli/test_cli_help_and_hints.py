"""Every command's help says what each value is in words, and every hint the command line
prints (its own, and the library's errors, warnings and notes it passes on, worded as its
options) names an option that the command it speaks of really has."""

from __future__ import annotations

import ast
import functools
import importlib
import re
from pathlib import Path

import pytest
import typer

from isocorrect.cli.main import app, main

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "isocorrect"
FLAG = re.compile(r"(?<![\w-])--[a-zA-Z][\w-]*")
#: "isocorrect apply …" (or "estimate-offset"): the options after it belong to that command.
NAMED = re.compile(r"isocorrect (inspect|apply|estimate-offset|compare|diagnose|simulate|"
                   r"effects|report|summarize|calibrate-photo)\b|\b(estimate-offset)\b")
ROOT_OPTIONS = {"--debug", "--quiet", "--version", "--help", "-h", "-q"}


def _group():
    return typer.main.get_command(app)


@functools.lru_cache(maxsize=None)
def options_of(command: str) -> set[str]:
    cmd = _group().commands[command]
    names = set(ROOT_OPTIONS)
    for p in cmd.params:
        names.update(getattr(p, "opts", ()))
        names.update(getattr(p, "secondary_opts", ()))
    return names


COMMANDS = sorted(_group().commands)


# -- help ---------------------------------------------------------------------------------

@pytest.mark.parametrize("command", COMMANDS)
def test_help_names_values_in_words_not_python_types(command, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")
    with pytest.raises(SystemExit) as ex:
        main([command, "--help"])
    assert ex.value.code == 0
    text = capsys.readouterr().out
    assert "Usage: isocorrect " + command in text
    # no <int>, <list[Path]>, <str> ... and no Python annotation syntax at all
    assert not re.search(r"<[A-Za-z_.]+(\[[^\]]*\])?>", text), text
    assert not re.search(r"\b(list|tuple|dict|Optional)\[", text), text
    for word in ("NoneType", "PosixPath", "<class"):
        assert word not in text
    # every option and argument has its own help
    cmd = _group().commands[command]
    assert cmd.help, command
    for p in cmd.params:
        if not getattr(p, "hidden", False):
            assert p.help and len(p.help) > 5, (command, p.name)


def test_root_help_lists_every_command(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    for c in COMMANDS:
        assert c in text


# -- hints -------------------------------------------------------------------------------

def _texts(tree: ast.AST):
    """(function name, text) of every string literal outside docstrings; an f-string is
    one text with ``…`` where its values go."""
    docs, inner = set(), set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.ClassDef)) and node.body:
            b = node.body[0]
            if isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant):
                docs.add(id(b.value))
        if isinstance(node, ast.JoinedStr):
            inner.update(id(v) for v in node.values)

    def visit(node, func):
        for child in ast.iter_child_nodes(node):
            name = child.name if isinstance(child, (ast.FunctionDef, ast.ClassDef)) else func
            if isinstance(child, ast.JoinedStr):
                yield name, "".join(v.value if isinstance(v, ast.Constant) else "…"
                                    for v in child.values)
            elif (isinstance(child, ast.Constant) and isinstance(child.value, str)
                  and id(child) not in docs and id(child) not in inner):
                yield name, child.value
            yield from visit(child, name)

    yield from visit(tree, "")


def _claims(text: str, default: set[str]):
    """(command or None, flag): each option a text names, with the command it belongs to
    (a command the text names before it, else one of ``default``)."""
    cuts = [(m.start(), m.group(1) or m.group(2)) for m in NAMED.finditer(text)]
    for m in FLAG.finditer(text):
        named = [c for pos, c in cuts if pos < m.start()]
        yield (named[-1] if named else None), m.group(0)


#: Who says the words of each CLI function shared between commands.
SHARED = {
    "apply_hint": {"apply"}, "plugin_effects": {"apply", "simulate", "effects"},
    "correction": {"apply"}, "rep_table": {"apply"}, "batch_table": {"apply"},
    "batch_warnings": {"apply"}, "comparison": {"compare", "diagnose"},
    "limb_angle_fit": {"compare"}, "candidates": {"diagnose"},
    "calibration_report": {"estimate-offset"}, "effect_catalogue": {"effects"},
    "session_info": {"inspect"}, "gravity": {"apply", "estimate-offset"},
    "choices_extra": {"apply"},
    "report": {"report"}, "thresholds": {"report", "summarize"},
    "summarize": {"summarize"}, "settings_from_options": {"apply", "report"},
    "build_settings": {"apply", "report"},
    # calibration_output's points estimate runs for estimate-offset --method points
    "estimate_from_points": {"estimate-offset"}, "_from_export": {"estimate-offset"},
}
#: Commands whose module is a file of cli/ (the others are shared: SHARED, or any command).
MODULE_COMMANDS = {
    "inspect_cmd": {"inspect"}, "apply_cmd": {"apply"},
    "estimate_offset_cmd": {"estimate-offset"}, "compare_cmd": {"compare"},
    "fit_run": {"compare", "diagnose"},
    "calibration_output": {"estimate-offset"},
    "apply_settings": {"apply", "report"}, "report_cmd": {"report"},
    "summarize_cmd": {"summarize"},
    "diagnose_cmd": {"diagnose"}, "simulate_cmd": {"simulate"}, "effects_cmd": {"effects"},
    "calibrate_photo_cmd": {"calibrate-photo"}, "progress_cmd": {"progress"},
    "main": {"inspect"},  # the root options, which every command has
}
#: Options that are arguments of a helper (the caller names the real option).
GENERIC = {"--flag"}


def _cli_claims():
    for path in sorted((PKG / "cli").glob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        reword = {}
        if path.stem.endswith("_cmd"):
            reword = getattr(importlib.import_module(f"isocorrect.cli.{path.stem}"), "REWORD", {})
        for func, text in _texts(tree):
            if text in reword:  # the words a command replaces, not words it prints
                continue
            owners = SHARED.get(func) or MODULE_COMMANDS.get(path.stem)
            for named, flag in _claims(text, owners or set()):
                yield path.stem, func, text, named, owners, flag


def test_every_hint_of_the_command_line_names_an_option_its_command_has():
    problems = []
    checked = 0
    for module, func, text, named, owners, flag in _cli_claims():
        if flag in GENERIC:
            continue
        targets = {named} if named else owners
        if not targets:
            if module in ("checks", "common", "options"):
                # shared helpers: the option must exist on at least one command
                targets = {next((c for c in COMMANDS if flag in options_of(c)), COMMANDS[0])}
            else:
                problems.append(f"{module}.{func}: no command known for {flag} in {text!r}")
                continue
        for c in targets:
            checked += 1
            if flag not in options_of(c):
                problems.append(f"{module}.{func}: {c} has no {flag} ({text!r})")
    assert checked > 100
    assert not problems, "\n".join(problems)


#: Which commands pass on the messages (errors, warnings, notes) of each part of the library.
LIBRARY_USERS = {
    "io": {"inspect", "apply", "estimate-offset", "compare", "diagnose", "report"},
    "calibrate": {"estimate-offset", "calibrate-photo"},
    "correct": {"apply", "report"},
    "physics/effects": {"apply", "compare", "diagnose", "simulate", "report"},
    "report/session.py": {"apply", "report"},
    "batch": {"apply"},
    "diagnose": {"compare", "diagnose"},
}


@functools.lru_cache(maxsize=None)
def wording_of(command: str) -> tuple:
    """A command's (flags, known options, reword): how it words the library's messages."""
    return _group().commands[command].callback.wording


@pytest.mark.slow
def test_every_library_hint_names_an_option_of_each_command_that_prints_it():
    """The library names keywords (```noise_nm```), no options; each command that prints its
    messages words them as its own options (:func:`isocorrect.cli.common.worded`), and
    every option it comes to name is one that command has."""
    from isocorrect.cli.common import worded

    problems = []
    checked = 0
    for part, users in LIBRARY_USERS.items():
        base = PKG / part
        files = sorted(base.rglob("*.py")) if base.is_dir() else [base]
        for path in files:
            for func, text in _texts(ast.parse(path.read_text(encoding="utf-8"))):
                for c in users:
                    words = worded(text, wording_of(c))
                    for named, flag in _claims(words, {c}):
                        checked += 1
                        if flag not in options_of(named or c):
                            problems.append(f"{path.relative_to(PKG)} ({func}) printed by "
                                            f"{named or c}: no {flag} in {words!r}")
    assert checked > 150
    assert not problems, "\n".join(problems)


def test_the_library_words_become_the_options_of_the_command_that_prints_them():
    from isocorrect.cli.common import worded

    text = "give `noise_nm`; `gravity` none; `limb_com_cm` 0.2; `strap_k_n_per_m`=9; `fs_hz`"
    assert worded(text, wording_of("apply")) == (
        "give --noise-nm; --gravity none; --limb-com-cm 0.2; --set strap_k_n_per_m=9; "
        "--column time=NAME")
    # inspect has none of them but --fs: the keywords stay as the library wrote them, but
    # for what the correction does (apply's --gravity)
    assert worded(text, wording_of("inspect")) == (
        "give `noise_nm`; isocorrect apply --gravity none; `limb_com_cm` 0.2; "
        "`strap_k_n_per_m`=9; --fs")
    est = wording_of("estimate-offset")
    assert worded("`gravity_model` none, `limb_com_m`, `fit_mgl`", est) == \
        "--gravity none, --limb-com-cm, --fit-limb-weight"
    # a hint at a correction becomes the apply command line that makes it
    assert worded("correct with `effects` angle_zero and `params` angle_zero_deg=VALUE", est) \
        == "correct with isocorrect apply … --effects angle_zero --set angle_zero_deg=VALUE"
    assert worded(text) == text  # outside a command: the library's words


def test_the_hint_walk_finds_a_planted_wrong_option():
    text = "give the value with --no-such-option"
    assert [f for _, f in _claims(text, {"apply"}) if f not in options_of("apply")] == \
        ["--no-such-option"]
    # an option named after another command is checked against that command
    assert list(_claims("next: isocorrect inspect FILE --fs 100", {"apply"})) == \
        [("inspect", "--fs")]


def test_apply_rewords_the_readers_hint_at_fs(tmp_path, capsys):
    from tests._cli import run

    f = tmp_path / "no_time.csv"
    f.write_text("angle_deg,velocity_deg_s,torque_nm\n" +
                 "".join(f"{-i * 0.5},{30},{20 + i % 7}\n" for i in range(400)))
    code, _, err = run(["apply", f, "--E", "0", "--phi-deg", "0"], capsys)
    assert code == 1 and "--fs" not in err.replace("inspect --fs", ""), err
    assert "time column" in err and len(err.strip().splitlines()) == 1
    code, out, err = run(["inspect", f, "--fs", "100", "--json"], capsys)
    assert code == 0, err


def test_bracketed_words_survive_the_terminal(tmp_path, capsys, monkeypatch):
    """Text from files and messages is never read as rich markup: the C3D install hint keeps
    its extra ``[c3d]`` in a batch's table, and a file name with brackets is printed whole."""
    import builtins

    from isocorrect.cli.main import main

    real_import = builtins.__import__

    def no_ezc3d(name, *args, **kw):
        if name == "ezc3d" or name.startswith("ezc3d."):
            raise ImportError("no ezc3d here")
        return real_import(name, *args, **kw)

    monkeypatch.setattr(builtins, "__import__", no_ezc3d)
    folder = tmp_path / "lab [b]"
    folder.mkdir()
    (folder / "trial [red].c3d").write_bytes(b"\x02\x50" + b"\x00" * 510)
    (folder / "c3d-map.toml").write_text('angle_frame = "knee"\n[channels.angle]\nlabel = "A"\n'
                                         'scale = 1.0\nunit = "deg"\n[channels.torque]\n'
                                         'label = "T"\nscale = 1.0\nunit = "N*m"\n')
    with pytest.raises(SystemExit):
        main(["apply", str(folder), "--E", "0.05", "--phi-deg", "90", "--out",
              str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert "isocorrect[c3d]" in err and "trial [red].c3d" in err
