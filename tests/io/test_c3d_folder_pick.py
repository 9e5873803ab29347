"""Which files a folder scan takes without ``--glob`` (``readable_by_default``): every
readable text/Parquet extension in any case, a ``.c3d`` only when its channel map lies beside
it (``NAME.c3d.toml`` or the folder's ``c3d-map.toml``), nothing else."""

from __future__ import annotations

import pytest

from isocorrect.correct.pipeline import READABLE_EXTENSIONS, readable_by_default
from isocorrect.io.readers.c3d import map_path


@pytest.mark.parametrize("ext", [e for e in READABLE_EXTENSIONS] + [e.upper() for e in
                                                                    READABLE_EXTENSIONS])
def test_readable_extensions_are_taken(tmp_path, ext):
    p = tmp_path / f"s{ext}"
    p.write_text("x")
    assert readable_by_default(p)


@pytest.mark.parametrize("name", ["trial.c3d", "Trial 1.C3D"])
def test_a_c3d_is_taken_only_with_its_map(tmp_path, name):
    p = tmp_path / name
    p.write_bytes(b"\x02\x50" + b"\x00" * 510)
    assert not readable_by_default(p) and map_path(p) is None
    own = tmp_path / (p.stem + ".c3d.toml")
    own.write_text("[channels]\n")
    assert readable_by_default(p) and map_path(p) == own
    own.unlink()
    (tmp_path / "c3d-map.toml").write_text("[channels]\n")
    assert readable_by_default(p) and map_path(p) == tmp_path / "c3d-map.toml"


@pytest.mark.parametrize("name", ["notes.docx", "photo.jpg", "session.csv.bak", "README"])
def test_other_files_are_not_taken(tmp_path, name):
    p = tmp_path / name
    p.write_text("x")
    assert not readable_by_default(p)


def test_a_folder_scan_takes_a_mapped_c3d_and_says_why_it_left_one_out(tmp_path):
    from isocorrect.batch import discover

    lab = tmp_path / "lab"
    (lab / "a").mkdir(parents=True)
    (lab / "b").mkdir()
    for d in ("a", "b"):
        (lab / d / "trial.c3d").write_bytes(b"\x02\x50" + b"\x00" * 510)
    (lab / "a" / "c3d-map.toml").write_text("[channels]\n")
    (lab / "b" / "session.csv").write_text("t,angle\n")
    found = discover(lab)
    assert found == [lab / "a" / "trial.c3d", lab / "b" / "session.csv"]
    (skipped, why), = found.skipped
    assert skipped == lab / "b" / "trial.c3d" and "channel map" in why
    assert discover(lab, ["*.c3d"]) == [lab / "a" / "trial.c3d", lab / "b" / "trial.c3d"]
