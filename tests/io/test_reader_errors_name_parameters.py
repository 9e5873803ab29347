"""A reader's error names the Python parameter to give (``fs_hz``, ``units``,
``columns``) and carries it as ``param``; the command line words the same error with its
own option (``--fs``, ``--unit``, ``--column``)."""

from __future__ import annotations

import pytest

from isocorrect.errors import InputError, ParameterError
from isocorrect.io.readers import read_session
from tests._cli import run

NO_TIME = "angle_deg,torque_nm\n" + "".join(f"{i * 0.5},{i % 7}\n" for i in range(60))
NO_TORQUE = "time_s,angle_deg\n" + "".join(f"{i * 0.01},{i * 0.5}\n" for i in range(60))


@pytest.fixture
def files(tmp_path):
    out = {}
    for name, text in (("no_time", NO_TIME), ("no_torque", NO_TORQUE)):
        out[name] = tmp_path / f"{name}.csv"
        out[name].write_text(text)
    return out


def test_a_table_without_time_asks_python_for_fs_hz(files):
    with pytest.raises(InputError) as err:
        read_session(files["no_time"])
    assert err.value.param == "fs_hz"
    assert "`fs_hz`" in str(err.value) and "--" not in str(err.value)
    # and given, the table is read at that rate
    s = read_session(files["no_time"], fs_hz=200.0)
    assert s.time_s[1] == pytest.approx(1 / 200.0)


@pytest.mark.parametrize("units,bad", [({"torque": "furlongs"}, "torque=furlongs"),
                                       ({"torque": "deg"}, "torque=deg"),
                                       ({"colour": "nm"}, "colour")])
def test_a_bad_unit_override_names_units(files, units, bad):
    with pytest.raises(ParameterError) as err:
        read_session(files["no_time"], units=units, fs_hz=100.0)
    assert err.value.param == "units" and err.value.value == bad
    assert str(err.value).startswith(f"`units` {bad}") and "--unit" not in str(err.value)


def test_a_missing_column_names_columns(files):
    with pytest.raises(InputError) as err:
        read_session(files["no_torque"])
    assert err.value.param == "columns"
    assert "`columns` torque=NAME" in str(err.value) and "--column" not in str(err.value)


def test_the_command_line_words_them_as_its_options(files, capsys):
    code, _, err = run(["inspect", files["no_time"]], capsys)
    assert code == 1 and "give the sampling rate with --fs" in err and "fs_hz" not in err
    code, _, err = run(["inspect", files["no_time"], "--fs", "100", "--unit",
                        "torque=furlongs"], capsys)
    assert code == 2 and "--unit torque=furlongs: unknown unit" in err and "`" not in err
    code, _, err = run(["inspect", files["no_torque"]], capsys)
    assert code == 1 and "name it with --column torque=NAME" in err
    # apply has no --fs: it says so in its own words
    code, _, err = run(["apply", files["no_time"], "--E", "0.05", "--phi-deg", "90"], capsys)
    assert code == 1 and "--column time=NAME (apply needs a time column" in err
    assert "fs_hz" not in err
