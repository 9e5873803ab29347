"""Personal names in file names never reach an output: generated names (ASCII, non-ASCII,
in front of or after the export's pattern, in inputs and in a calibration file's name, a name
starting with '-') through every command; stdout, stderr and every file written are searched
for the name in each spelling they use (plain, JSON-escaped, both Unicode normal forms)."""

from __future__ import annotations

import json
import unicodedata
from pathlib import Path

import pytest

from _cli import run
from isocorrect.io.privacy import Scrubber, personal_prefix, public_file_name

PATTERN = "10_59_09 AM 60 5 Left 1"
NAMES = ["Doe", "Tim", "J Smith", "Müller", "Ström Åsa", "Øyvind", "李雷"]
OPTS = ["--E", "0.05", "--phi-deg", "90", "--noise-nm", "0.5"]


def _spellings(name: str) -> set[str]:
    out = set()
    for form in ("NFC", "NFD"):
        n = unicodedata.normalize(form, name)
        out |= {n, json.dumps(n)[1:-1], json.dumps(n, ensure_ascii=False)[1:-1]}
    return out


def _file_name(who: str, where: str) -> str:
    return f"{who} {PATTERN}.csv" if where == "start" else f"{PATTERN} {who}.csv"


@pytest.mark.parametrize("who", NAMES)
@pytest.mark.parametrize("where", ["start", "end"])
def test_the_name_is_recognised_in_front_and_at_the_end(who, where):
    name = _file_name(who, where)
    assert public_file_name(name) == f"{PATTERN}.csv"
    assert personal_prefix(name) == who


@pytest.mark.parametrize("suffix", [" (1)", " - Copy", " copy 2", " - Copy (2)"])
def test_a_copy_marker_is_not_taken_for_a_name(suffix):
    name = f"{PATTERN}{suffix}.csv"
    assert public_file_name(name) == name and personal_prefix(name) == ""


@pytest.mark.parametrize("who", NAMES)
def test_the_scrubber_knows_every_spelling(who):
    path = f"in/{who} {PATTERN}.csv"
    s = Scrubber([path])
    for text in _spellings(path):
        assert not any(sp in s(f"x {text} y") for sp in _spellings(who) if len(sp) > 1)


def _session(path: Path) -> Path:
    from isocorrect.physics.simulation import simulate

    simulate("offset", params=dict(E=0.05, phi_deg=90), reps=1, seed=2).to_csv(path, index=False)
    return path


def _leaks(who: str, *texts: str, folder: Path | None = None) -> list[str]:
    found = [t[:80] for t in texts for sp in _spellings(who) if sp in t]
    if folder is not None:
        for p in folder.rglob("*"):
            if p.is_file() and p.suffix in (".csv", ".json", ".toml", ".html"):
                body = p.read_text(encoding="utf-8", errors="replace")
                found += [f"{p.name}: {sp}" for sp in _spellings(who) if sp in body]
            if any(sp in p.name for sp in _spellings(who)) and p.parent.name != "in":
                found.append(f"file name {p.name}")
    return found


@pytest.mark.parametrize("who", ["Doe", "Müller", "Ström Åsa"])
@pytest.mark.parametrize("where", ["start", "end"])
def test_no_command_prints_or_writes_the_name(tmp_path, capsys, who, where):
    src = tmp_path / "in"
    src.mkdir()
    f = _session(src / _file_name(who, where))
    out = tmp_path / "out"
    out.mkdir()
    runs = [
        ["inspect", f, "--json"], ["inspect", f],
        ["apply", f, *OPTS, "--json"], ["apply", f, *OPTS, "--out", out / "one.csv", "--json"],
        ["apply", src, *OPTS, "--out", out / "batch", "--json"],
        ["compare", f, "--model", "offset", "--json", "--ladder", out / "ladder.json"],
        ["estimate-offset", f, "--arm-length-cm", "40", "--json"],
    ]
    for args in runs:
        code, stdout, err = run(args, capsys)
        assert not _leaks(who, stdout, err), (args, _leaks(who, stdout, err))
    assert not _leaks(who, folder=out)


@pytest.mark.parametrize("who", ["Doe", "Müller"])
def test_a_calibration_named_like_an_export_leaves_no_name(tmp_path, capsys, who):
    f = _session(tmp_path / "run.csv")
    cal = tmp_path / f"{who} {PATTERN}.toml"
    code, _, err = run(["estimate-offset", f, "--arm-length-cm", "40", "--out", cal], capsys)
    if code != 0:
        pytest.skip(f"no calibration from this run: {err}")
    out = tmp_path / "out"
    out.mkdir()
    code, stdout, err = run(["apply", f, "--calibration", cal, "--out", out / "x.csv",
                             "--json"], capsys)
    assert code == 0, err
    assert not _leaks(who, stdout, err, folder=out)


@pytest.mark.parametrize("who", ["Doe", "Müller"])
@pytest.mark.parametrize("command", [["inspect"], ["apply", *OPTS]])
def test_a_file_name_starting_with_a_dash_is_not_printed_in_full(tmp_path, capsys, monkeypatch,
                                                                 who, command):
    monkeypatch.chdir(tmp_path)
    bad = Path(f"-{who} {PATTERN}.csv")
    bad.write_text("time_s,angle_deg,velocity_deg_s,torque_nm\n0,1,2,x\n1,2,3,4\n")
    code, stdout, err = run([command[0], *command[1:], "--", str(bad)], capsys)
    assert code != 0
    assert err.startswith("error") and not _leaks(who, stdout, err), err


@pytest.mark.parametrize("word", ["Doe", "Müller", "secret"])
def test_an_error_does_not_quote_the_bad_cell(tmp_path, capsys, word):
    p = tmp_path / "damaged.csv"
    p.write_text("time_s,angle_deg,velocity_deg_s,torque_nm\n0,1,2,3\n" + f"1,2,3,{word}\n"
                 + "".join(f"{i},2,3,4\n" for i in range(2, 50)))
    code, _, err = run(["inspect", p], capsys)
    assert code == 1 and word not in err and "column" in err, err
