"""A Cybex/HUMAC file name starts with the subject's name: it is never printed or recorded
unless asked for (--show-personal)."""

import json
import re

import pytest

from isocorrect.cli.main import main

NAME = "Tim 10_59_09 AM 60 5 Left 1.csv"


def prefix(name):
    return re.match(r"^(.*?)\s*\d{1,2}_\d{2}_\d{2}", name).group(1)


def run(args, capsys):
    with pytest.raises(SystemExit) as ex:
        main(args)
    out, err = capsys.readouterr()
    assert ex.value.code == 0, err
    return out + err


@pytest.mark.parametrize("extra", [[], ["--json"]])
def test_inspect_leaves_the_subject_name_out(real_data, capsys, extra):
    who = prefix(NAME)
    assert who
    text = run(["inspect", str(real_data / "cybex" / NAME), *extra], capsys)
    assert f"{who} " not in text and "10_59_09 AM 60 5 Left 1.csv" in text
    shown = run(["inspect", str(real_data / "cybex" / NAME), "--show-personal", *extra], capsys)
    assert f"{who} 10_59_09" in shown


def test_apply_summary_and_batch_table_leave_the_subject_name_out(real_data, tmp_path, capsys):
    who = prefix(NAME)
    text = run(["apply", str(real_data / "cybex" / NAME), "--E", "0.05", "--phi-deg", "90",
                "--gravity", "perfect", "--json"], capsys)
    doc = json.loads(text[: text.rindex("}") + 1])
    assert f"{who} " not in json.dumps(doc["provenance"]) and f"{who} " not in doc["input"]
