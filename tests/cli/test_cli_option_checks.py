"""Bad option values: one line naming the option, exit 2, said before any file is read or
fit is run, nothing written; and library errors that carry a parameter are worded with the
option of the command that was run."""

from __future__ import annotations

import math

import pytest

from isocorrect.errors import IsocorrectError, ParameterError
from tests._cli import run


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A simulated isokinetic run with a reference, and an isometric calibration table."""
    from isocorrect.cli.main import main

    d = tmp_path_factory.mktemp("runs")
    for name, extra in (("run.csv", []),
                        ("iso.csv", ["--protocol", "isometric", "--n-angles", "3",
                                     "--hold-s", "1"])):
        try:
            main(["--quiet", "simulate", "-o", str(d / name), "--effects", "offset",
                  "--set", "E=0.08", "--set", "phi_deg=100", "--noise-nm", "0.2", *extra])
        except SystemExit as exc:
            assert exc.code in (0, None)
    return d


def _case(cmd: str, *args: str):
    return pytest.param(cmd, list(args), id=f"{cmd} {' '.join(args)}")


RUN_OPTS = ["--E", "0.05", "--phi-deg", "90"]

#: (command, its arguments after the input, the option the error must name)
CASES = []
for value in ("0", "nan", "-15", "inf"):
    CASES += [("compare", ["--bin-deg", value], "--bin-deg"),
              ("diagnose", ["--bin-deg", value], "--bin-deg")]
for value in ("0", "-100", "nan"):
    CASES += [("inspect", ["--fs", value], "--fs"),
              ("estimate-offset", ["--arm-length-cm", "40", "--fs", value], "--fs"),
              ("compare", ["--fs", value], "--fs")]
for value in ("0", "-40", "nan"):
    CASES += [("compare", ["--arm-length-cm", value], "--arm-length-cm"),
              ("diagnose", ["--arm-length-cm", value], "--arm-length-cm"),
              ("estimate-offset", ["--arm-length-cm", value], "--arm-length-cm")]
for value in ("0", "-3"):
    CASES += [("estimate-offset", ["--arm-length-cm", "40", "--bins", value], "--bins"),
              ("estimate-offset", ["--arm-length-cm", "40", "--bootstrap", value,
                                   "--uncertainty", "bootstrap"], "--bootstrap"),
              ("apply", [*RUN_OPTS, "--workers", value], "--workers")]
for value in ("-1", "-5"):
    CASES.append(("diagnose", ["--steps", value], "--steps"))
CASES.append(("diagnose", ["--folds", "1"], "--folds"))
for value in ("nan", "-1", "0", "inf"):
    CASES.append(("estimate-offset", ["--arm-length-cm", "40", "--loss", "huber",
                                      "--f-scale", value], "--f-scale"))
for name in ("x.xyz", "x.txt", "x"):
    CASES.append(("estimate-offset", ["--arm-length-cm", "40", "--plot", "{tmp}/" + name],
                  "--plot"))
    CASES.append(("compare", ["--ladder", "{tmp}/" + name], "--ladder"))
for name in ("x.xlsx", "x.txt", "file.txt/", "{dir}/"):
    CASES.append(("estimate-offset", ["--arm-length-cm", "40", "--out", "{tmp}/" + name],
                  "--out"))
    CASES.append(("simulate", ["--out", "{tmp}/" + name], "--out"))
for name in ("x.xlsx", "x.json", "{file}/"):
    CASES.append(("apply", [*RUN_OPTS, "--out", "{tmp}/" + name], "--out"))
CASES += [("estimate-offset", ["--arm-length-cm", "40", "--method", "guess"], "--method"),
          ("estimate-offset", ["--arm-length-cm", "40", "--uncertainty", "magic"],
           "--uncertainty"),
          ("compare", ["--model", "offset+wobble"], "--model"),
          ("compare", ["--set", "bogus=1"], "--set"),
          ("compare", ["--set", "arm_length_m=0.4", "--arm-length-cm", "40"],
           "--arm-length-cm"),
          ("apply", [*RUN_OPTS, "--format", "xlsx"], "--format")]


def _argv(cmd, args, files, tmp_path):
    (tmp_path / "a_file.txt").write_text("x")
    (tmp_path / "a_dir").mkdir(exist_ok=True)
    fill = {"{tmp}": str(tmp_path), "{file}": "a_file.txt", "{dir}": "a_dir"}
    out = []
    for a in args:
        for k, v in fill.items():
            a = a.replace(k, v)
        out.append(a)
    inp = files / ("iso.csv" if cmd == "estimate-offset" else "run.csv")
    if cmd == "simulate":
        return [cmd, *out]
    return [cmd, str(inp), *out]


@pytest.mark.parametrize("cmd,args,flag", CASES,
                         ids=[f"{c} {' '.join(a)}" for c, a, _ in CASES])
def test_bad_option_is_one_line_naming_it_exit_2_nothing_written(cmd, args, flag, files,
                                                                  tmp_path, capsys):
    before = {p.name for p in tmp_path.iterdir()}
    argv = _argv(cmd, args, files, tmp_path)
    before = {p.name for p in tmp_path.iterdir()}
    code, out, err = run(argv, capsys)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, (argv, err)
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert flag in lines[0], err
    assert "Traceback" not in err and "fit" not in lines[0].lower().split(":")[0]
    # said before the work: no auto-method note, no fit result, no file
    assert "method:" not in err and out == ""
    assert {p.name for p in tmp_path.iterdir()} == before


def test_the_cases_cover_every_command_that_takes_a_number_or_a_file():
    assert {c for c, _, _ in CASES} >= {"inspect", "apply", "estimate-offset", "compare",
                                         "diagnose", "simulate"}
    assert len(CASES) > 60


# -- library parameters worded as the command's options --------------------------------

def test_error_text_names_the_option_in_the_command_s_units():
    from isocorrect.cli.common import error_text

    exc = ParameterError("the arm length must be positive", param="arm_length_m", value=-0.4)
    text = error_text(exc, {"arm_length_m": ("--arm-length-cm", 100)}, {"--arm-length-cm"})
    assert text == "--arm-length-cm -40: the arm length must be positive"
    # default: -- and the name with dashes, where the command has that option
    exc = ParameterError("must be positive", param="limb_mass_kg", value=-1.0, path="a.csv")
    assert error_text(exc, {}, {"--limb-mass-kg"}) == "--limb-mass-kg -1: a.csv: must be positive"
    # a command without that option but with --set: as the user would give it there
    assert error_text(exc, {}, {"--set"}) == "--set limb_mass_kg=-1: a.csv: must be positive"
    # no option to name: the library's own words
    assert error_text(exc, {}, {"--json"}) == "a.csv: must be positive"
    # a message that already names the option is not prefixed twice
    exc = ParameterError("--limb-mass-kg must be positive", param="limb_mass_kg", value=-1.0)
    assert error_text(exc, {}, {"--limb-mass-kg"}) == "--limb-mass-kg must be positive"
    # no value: the option alone
    exc = IsocorrectError("is needed here", param="weigh_angle_deg")
    assert error_text(exc, {}, {"--weigh-angle-deg"}) == "--weigh-angle-deg: is needed here"


@pytest.mark.parametrize("cmd,param,value,expect", [
    ("compare", "arm_length_m", 0.05, "--arm-length-cm 5:"),
    ("diagnose", "arm_length_m", 1.5, "--arm-length-cm 150:"),
    ("compare", "strap_k_n_per_m", -3.0, "--set strap_k_n_per_m=-3:"),
    ("diagnose", "fs_hz", -1.0, "--fs -1:"),
    ("compare", "bin_deg", 0.0, "--bin-deg 0:"),
])
def test_a_library_error_with_a_parameter_names_the_command_s_option(cmd, param, value,
                                                                      expect, files,
                                                                      monkeypatch, capsys):
    import isocorrect.diagnose.run as R

    def broken(*a, **k):
        raise ParameterError("out of range", param=param, value=value)

    monkeypatch.setattr(R, "load_run", broken)
    code, _, err = run([cmd, files / "run.csv"], capsys)
    assert code == 2
    assert err.strip() == f"error: {expect} out of range", err


def test_apply_names_its_own_options_for_library_parameters(files, monkeypatch, capsys):
    import isocorrect.correct.pipeline as A

    def broken(*a, **k):
        raise ParameterError("is not plausible", param="limb_com_m", value=0.9)

    monkeypatch.setattr(A, "correct_file", broken)
    code, _, err = run(["apply", files / "run.csv", *RUN_OPTS], capsys)
    assert code == 2 and err.strip() == "error: --limb-com-cm 90: is not plausible", err


def test_values_that_are_fine_pass_the_checks(files, tmp_path, capsys):
    code, out, err = run(["compare", files / "run.csv", "--bin-deg", "10",
                          "--arm-length-cm", "40", "--ladder", tmp_path / "l.json", "--json"],
                         capsys)
    assert code == 0, err
    assert (tmp_path / "l.json").exists()
    assert not math.isnan(len(out))
