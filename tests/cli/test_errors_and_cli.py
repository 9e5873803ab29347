"""Bad parameters: clear one-line errors in the library and the CLI (exit 2),
and every command has help."""

import subprocess
import sys

import pytest

from isocorrect import Model
from isocorrect.cli.main import COMMAND_MODULES, app, main
from isocorrect.errors import ParameterError


@pytest.mark.parametrize("params,needle", [
    ({"E": 1.0}, "E = 1"),
    ({"E": -0.2}, "E = -0.2"),
    ({"E": float("nan")}, "not a finite"),
    ({"arm_length_m": -0.4}, "arm_length_m"),
    ({"E": "abc"}, "not a number"),
    ({"bogus": 1}, "unknown parameter 'bogus'"),
])
def test_library_rejects_bad_parameters(params, needle):
    with pytest.raises(ParameterError, match=needle):
        Model("offset+gravity", **params)


def test_library_rejects_negative_mass_and_parameter_of_absent_effect():
    with pytest.raises(ParameterError, match="limb_mass_kg"):
        Model("offset+gravity", limb_mass_kg=-1)
    with pytest.raises(ParameterError, match="belongs to effect 'strap'"):
        Model("offset", strap_k_n_per_m=500)
    with pytest.raises(ParameterError, match="unknown effect"):
        Model("offset+wobble")


def run(args):
    return subprocess.run([sys.executable, "-m", "isocorrect", *args], capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize("args,needle", [
    (["--set", "E=1.5"], "E = 1.5"),
    (["--set", "arm_length_m=-1"], "arm_length_m"),
    (["--set", "E=nan"], "not a finite"),
    (["--effects", "offset,wobble"], "unknown effect"),
    (["--protocol", "sideways"], "protocol"),
    (["--reps", "many"], "--reps"),
    (["--range-deg", "10", "-10"], "range"),
])
def test_cli_bad_parameters_exit_2_with_one_line(tmp_path, args, needle):
    out = tmp_path / "s.csv"
    res = run(["simulate", "-o", str(out), *args])
    assert res.returncode == 2, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0], res.stderr
    assert "Traceback" not in res.stderr
    assert not out.exists()


def test_debug_shows_traceback(tmp_path):
    res = run(["--debug", "simulate", "-o", str(tmp_path / "s.csv"), "--set", "E=1.5"])
    assert res.returncode != 0 and "Traceback" in res.stderr


def test_every_command_has_help(capsys):
    names = [c.name for c in app.registered_commands]
    assert "simulate" in names and "effects" in names
    for name in names:
        with pytest.raises(SystemExit) as ex:
            main([name, "--help"])
        assert ex.value.code == 0
        text = capsys.readouterr().out
        assert "Usage" in text and len(text) > 200, name
    # every command module that exists registered at least one command
    import importlib.util
    present = [m for m in COMMAND_MODULES if importlib.util.find_spec(f"isocorrect.cli.{m}")]
    assert len(names) >= len(present)


def test_public_api_names_resolve_and_import_lazily():
    import subprocess
    import sys

    import isocorrect as ic

    for name in ic.__all__:
        assert getattr(ic, name) is not None, name
    # importing the package itself loads none of the numerical libraries
    code = ("import sys, isocorrect; "
            "print(','.join(m for m in ('numpy', 'pandas', 'scipy') if m in sys.modules))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.stdout.strip() == ""


def test_no_color_means_no_escape_codes_even_on_a_terminal(monkeypatch):
    import io

    from isocorrect.cli import common

    class Tty(io.StringIO):
        def isatty(self):
            return True

    buf = Tty()
    monkeypatch.setattr(common.sys, "stdout", buf)
    monkeypatch.setenv("NO_COLOR", "1")
    con = common.out_console()
    con.file = buf
    from rich.text import Text

    con.print(Text("peak", style="bold"), Text("150", style="red"))  # styled, no markup read
    assert "\x1b[" not in buf.getvalue() and "peak 150" in buf.getvalue()
