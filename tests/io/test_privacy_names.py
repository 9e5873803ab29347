"""A Cybex/HUMAC file name starts with the subject's name: it is never printed or recorded
unless asked for (--show-personal)."""

import re

import pytest

from isocorrect.cli.main import main

CYBEX = ["Tim 10_59_09 AM 60 5 Left 1.csv", "CRC 10_38_18 AM 55 1 Right 1.csv",
         "CRC 10_38_18 AM 60 4 Right 10.csv"]


def prefix(name):
    return re.match(r"^(.*?)\s*\d{1,2}_\d{2}_\d{2}", name).group(1)


def run(args, capsys):
    with pytest.raises(SystemExit) as ex:
        main(args)
    out, err = capsys.readouterr()
    assert ex.value.code == 0, err
    return out + err


def word(who):
    """The subject's name as a whole word, in any case (``Tim`` also as ``cybex-tim``)."""
    return re.compile(rf"(?<![A-Za-z]){re.escape(who)}(?![A-Za-z])", re.IGNORECASE)


@pytest.mark.parametrize("name", CYBEX)
@pytest.mark.parametrize("extra", [[], ["--json"]])
def test_inspect_leaves_the_subject_name_out(real_data, capsys, extra, name):
    who = prefix(name)
    assert who
    text = run(["inspect", str(real_data / "cybex" / name), *extra], capsys)
    assert not word(who).search(text), f"{who!r} printed"
    # the rest of the file name is printed whole, on one line, however long the path
    public = name[len(who):].strip()
    assert public in text
    shown = run(["inspect", str(real_data / "cybex" / name), "--show-personal", *extra], capsys)
    assert f"{who} {public}" in shown


@pytest.mark.parametrize("name", CYBEX)
def test_apply_outputs_leave_the_subject_name_out(real_data, tmp_path, capsys, name):
    who = prefix(name)
    text = run(["apply", str(real_data / "cybex" / name), "--E", "0.05", "--phi-deg", "90",
                "--gravity", "perfect", "--json", "--out", str(tmp_path) + "/"], capsys)
    assert not word(who).search(text), f"{who!r} printed"
    written = sorted(tmp_path.iterdir())
    assert written
    for f in written:
        assert not word(who).search(f.name)
        assert not word(who).search(f.read_text(encoding="utf-8", errors="replace")), f.name


def _contrex_first_name(path):
    """The subject's first name, read from the file's [session] section independently."""
    for line in path.read_bytes().decode("cp1252").splitlines():
        if line.startswith("subject name first\t"):
            return line.split("\t")[1].strip()
    return ""


@pytest.mark.parametrize("ctm", ["CTM380.CTM", "CTM387.CTM"])
def test_contrex_session_section_stays_out(real_data, tmp_path, capsys, ctm):
    path = real_data / "contrex" / ctm
    first = _contrex_first_name(path)
    assert first  # the sample files carry one
    pattern = word(first)
    for extra in ([], ["--json"]):
        text = run(["inspect", str(path), *extra], capsys)
        assert not pattern.search(text) and "subject weight" not in text
    text = run(["apply", str(path), "--E", "0.05", "--phi-deg", "90", "--json",
                "--out", str(tmp_path) + "/"], capsys)
    assert not pattern.search(text)
    for f in tmp_path.iterdir():
        assert not pattern.search(f.read_text(encoding="utf-8", errors="replace")), f.name
    assert pattern.search(run(["inspect", str(path), "--show-personal"], capsys))
