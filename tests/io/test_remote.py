"""Inputs and outputs as fsspec URLs: a remote folder batch writes what a local one writes, its
resume rule holds for remote outputs, a remote input is never changed, and a missing URL, an
unknown protocol or one whose file system is not installed is one line that never shows the
URL's credentials. Uses fsspec's in-process ``memory://`` file system (no network)."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from isocorrect.io.remote import is_url, shown_url
from _cli import run

fsspec = pytest.importorskip("fsspec")

ROOT = Path(__file__).resolve().parents[2]
CLINIC = ROOT / "sample_data" / "clinic"
OPTS = ["--offset-cm", "3", "--arm-length-cm", "40", "--phi-deg", "100", "--limb-mass-kg", "4.5",
        "--limb-com-cm", "20", "--noise-nm", "0.5"]
_DATE = re.compile(r'"created_utc": "[^"]*"')


@pytest.fixture()
def bucket(tmp_path):
    """A fresh ``memory://`` bucket holding the sample clinic (plus a hidden file and an old
    output, which a folder scan leaves out); removed afterwards."""
    fs = fsspec.filesystem("memory")
    name = f"/b-{tmp_path.name}"
    for p in sorted(CLINIC.rglob("*.csv")):
        fs.pipe(f"{name}/clinic/{p.relative_to(CLINIC).as_posix()}", p.read_bytes())
    fs.pipe(f"{name}/clinic/.notes.csv", b"hidden")
    fs.pipe(f"{name}/clinic/Patient 01/old_corrected.csv", b"an earlier output")
    yield fs, name
    fs.rm(name, recursive=True)


def _local_clinic(tmp_path) -> Path:
    root = tmp_path / "clinic"
    shutil.copytree(CLINIC, root, ignore=shutil.ignore_patterns("*.json"))
    (root / ".notes.csv").write_bytes(b"hidden")
    (root / "Patient 01" / "old_corrected.csv").write_bytes(b"an earlier output")
    return root


def _remote_files(fs, base: str) -> dict[str, bytes]:
    return {p[len(base) + 1:]: fs.cat_file(p) for p in fs.find(base)}


def comparable_movements(rel: str, data: bytes) -> bytes:
    """A sidecar without its date (the only field two runs may differ in)."""
    return _DATE.sub('"created_utc": ""', data.decode()).encode() if rel.endswith(".json") \
        else data


def test_a_remote_folder_batch_writes_what_a_local_one_writes(bucket, tmp_path, capsys):
    fs, b = bucket
    before = _remote_files(fs, f"{b}/clinic")
    code, out, err = run(["apply", f"memory:/{b}/clinic/", "--out", f"memory:/{b}/corrected/",
                          *OPTS, "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["counts"] == {"ok": 5, "skipped": 2, "failed": 0}
    assert all(o.startswith(f"memory:/{b}/corrected/") for f in doc["files"]
               for o in f["outputs"])
    assert "isocorrect-remote-" not in out + err  # no staging path is shown
    local = tmp_path / "local"
    code, _, err = run(["apply", _local_clinic(tmp_path), "--out", local, *OPTS], capsys)
    assert code == 0, err
    want = {p.relative_to(local).as_posix(): p.read_bytes() for p in local.rglob("*")
            if p.is_file() and not p.name.startswith(".")}
    got = _remote_files(fs, f"{b}/corrected")
    assert sorted(got) == sorted(want) and len(got) == 20
    for rel in want:
        assert comparable_movements(rel, got[rel]) == comparable_movements(rel, want[rel]), rel
    assert _remote_files(fs, f"{b}/clinic") == before  # inputs never changed
    assert not any(".tmp" in p for p in fs.find(b))  # no temporary left


def test_resume_skips_current_remote_outputs_and_redoes_changed_ones(bucket, capsys):
    fs, b = bucket
    args = ["apply", f"memory:/{b}/clinic", "--out", f"memory:/{b}/corrected", *OPTS, "--json"]
    assert run(args, capsys)[0] == 0
    code, out, _ = run(args, capsys)
    files = {f["file"]: f for f in json.loads(out)["files"]}
    assert code == 0 and sum(f["reason"].startswith("outputs current") for f in
                             files.values()) == 5
    out_csv = f"{b}/corrected/Patient 02/knee 60dps right_corrected.csv"
    fs.pipe(out_csv, fs.cat_file(out_csv)[:-10])  # an output truncated since it was written
    inp = f"{b}/clinic/Patient 03/knee con-ecc 30dps.csv"
    fs.pipe(inp, fs.cat_file(inp).replace(b"\n", b"\r\n"))  # the same data, other bytes
    code, out, _ = run(args, capsys)
    files = {f["file"]: f for f in json.loads(out)["files"]}
    assert code == 0
    assert files["Patient 02/knee 60dps right.csv"]["status"] == "ok"
    assert "not as written" in files["Patient 02/knee 60dps right.csv"]["reason"]
    assert files["Patient 03/knee con-ecc 30dps.csv"]["reason"].startswith("redone, input")
    assert files["Patient 01/knee 60dps left.csv"]["status"] == "skipped"
    code, out, _ = run(args + ["--force"], capsys)
    assert code == 0 and json.loads(out)["counts"]["ok"] == 5


def test_one_remote_file_to_a_remote_folder_and_to_a_remote_file(bucket, tmp_path, capsys):
    fs, b = bucket
    src = f"memory:/{b}/clinic/Patient 01/knee 60dps left.csv"
    code, _, err = run(["apply", src, "--out", f"memory:/{b}/one/", *OPTS], capsys)
    assert code == 0, err
    assert f"memory:/{b}/one/knee 60dps left_corrected.csv" in err
    assert sorted(_remote_files(fs, f"{b}/one")) == [
        "knee 60dps left_corrected.csv", "knee 60dps left_corrected.csv.provenance.json",
        "knee 60dps left_corrected_reps.csv", "knee 60dps left_corrected_reps.csv.provenance.json"]
    code, _, err = run(["apply", src, "--out", f"memory:/{b}/two/k.parquet", *OPTS], capsys)
    assert code == 0, err
    assert sorted(_remote_files(fs, f"{b}/two")) == [
        "k.parquet", "k.parquet.provenance.json", "k_reps.csv", "k_reps.csv.provenance.json"]
    local = tmp_path / "k.parquet"
    assert run(["apply", CLINIC / "Patient 01" / "knee 60dps left.csv", "--out", local, *OPTS],
               capsys)[0] == 0
    assert fs.cat_file(f"{b}/two/k_reps.csv") == (tmp_path / "k_reps.csv").read_bytes()


def test_a_local_folder_to_a_remote_folder(bucket, tmp_path, capsys):
    fs, b = bucket
    code, _, err = run(["apply", _local_clinic(tmp_path), "--out", f"memory:/{b}/up/", *OPTS],
                       capsys)
    assert code == 0, err
    assert len(_remote_files(fs, f"{b}/up")) == 20


@pytest.mark.parametrize("url, words, want", [
    ("memory://{b}/clinic/nothing.csv", "no such file or folder", 1),
    ("memory://{b}/nowhere/", "no such file or folder", 1),
    ("nosuchproto://{b}/x.csv", "unknown protocol 'nosuchproto'", 1),
])
def test_a_url_that_cannot_be_read_is_one_line(bucket, capsys, url, words, want):
    _, b = bucket
    code, out, err = run(["apply", url.format(b=b.lstrip("/")), *OPTS], capsys)
    assert code == want
    lines = err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and url.format(b=b.lstrip("/")) in lines[0]
    assert "Traceback" not in err and out == ""


def test_a_protocol_whose_file_system_is_not_installed_says_what_to_install(capsys):
    try:
        import s3fs  # noqa: F401

        pytest.skip("s3fs is installed")
    except ImportError:
        pass
    code, _, err = run(["apply", "s3://KEY:SECRET@bucket/clinic/x.csv?X-Amz-Signature=abc",
                        *OPTS], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "isocorrect[remote]" in err and "s3://bucket/clinic/x.csv" in err
    assert "SECRET" not in err and "Signature" not in err


def test_an_output_folder_that_is_the_remote_input_folder_is_refused(bucket, capsys):
    fs, b = bucket
    code, _, err = run(["apply", f"memory:/{b}/clinic/", "--out", f"memory:/{b}/clinic",
                        *OPTS], capsys)
    assert code == 2 and "input folder" in err
    assert not any("_corrected_reps" in p for p in fs.find(b))


def test_a_bad_remote_file_fails_on_its_own_line_naming_its_url(bucket, capsys):
    fs, b = bucket
    fs.pipe(f"{b}/clinic/Patient 01/Doe 10_38_18 AM 60 4 Right 10.csv", b"a,b\nx,y\n")
    code, out, err = run(["apply", f"memory:/{b}/clinic/", "--out", f"memory:/{b}/c/", *OPTS,
                          "--json"], capsys)
    assert code == 1
    failed = [f for f in json.loads(out)["files"] if f["status"] == "failed"]
    assert len(failed) == 1 and "Doe" not in out + err
    assert "isocorrect-remote-" not in out + err
    assert json.loads(out)["counts"]["ok"] == 5


@given(scheme=st.sampled_from(["s3", "gcs", "memory", "abfs", "http"]),
       user=st.text("abcXYZ019-_.~", min_size=1, max_size=12),
       secret=st.text("abcXYZ019-_.~%", min_size=1, max_size=12),
       query=st.text("abc=&019XYZ%", min_size=1, max_size=20))
@settings(max_examples=60, suppress_health_check=[HealthCheck.too_slow])
def test_shown_urls_never_hold_credentials_or_queries(scheme, user, secret, query):
    url = f"{scheme}://{user}:{secret}@bucket/clinic/a.csv?{query}"
    assert shown_url(url) == f"{scheme}://bucket/clinic/a.csv"
    assert is_url(url)


@pytest.mark.parametrize("text, want", [
    ("s3://b/x", True), ("file:///tmp/x", True), ("memory://x", True), ("gcs://b", True),
    (r"C:\clinic\x.csv", False), ("C://clinic/x.csv", False), ("clinic/x.csv", False),
    ("/tmp/s3://x", False), ("-", False), ("weird:name.csv", False),
])
def test_what_is_a_url(text, want):
    assert is_url(text) is want


@pytest.mark.slow
def test_a_remote_batch_on_a_local_dask_cluster(bucket, tmp_path, capsys):
    pytest.importorskip("distributed")
    fs, b = bucket
    args = ["apply", f"memory:/{b}/clinic/Patient 01", "--out", f"memory:/{b}/{{}}/", *OPTS,
            "--workers", "2"]
    code, _, err = run([a.format("dask") for a in args] + ["--scheduler", "local"], capsys)
    assert code == 0, err
    assert run([a.format("pool") for a in args], capsys)[0] == 0
    dask, pool = _remote_files(fs, f"{b}/dask"), _remote_files(fs, f"{b}/pool")
    assert len(dask) == 8 and dask.keys() == pool.keys()
    for rel in pool:
        assert comparable_movements(rel, dask[rel]) == comparable_movements(rel, pool[rel]), rel


def test_an_output_folder_inside_the_remote_input_folder_is_not_read_back(bucket, capsys):
    fs, b = bucket
    args = ["apply", f"memory:/{b}/clinic/", "--out", f"memory:/{b}/clinic/corrected/", *OPTS,
            "--json"]
    code, out, err = run(args, capsys)
    assert code == 0, err
    first = json.loads(out)["counts"]
    code, out, err = run(args, capsys)
    files = json.loads(out)["files"]
    assert code == 0 and first == {"ok": 5, "skipped": 2, "failed": 0}
    assert len(files) == 7 and not any(f["file"].startswith("corrected") for f in files)


def test_without_fsspec_a_url_is_one_usage_line(monkeypatch, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "fsspec", None)  # as if not installed
    code, _, err = run(["apply", "memory://b/x.csv", *OPTS], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "pip install 'isocorrect[remote]'" in err


@pytest.mark.slow
def test_file_urls_and_a_remote_report_folder(bucket, tmp_path, capsys):
    fs, b = bucket
    src = CLINIC / "Patient 02" / "knee isometric right.csv"
    code, _, err = run(["apply", f"file://{src}", "--out", f"file://{tmp_path}/out/",
                        "--report", f"memory:/{b}/reports", *OPTS], capsys)
    assert code == 0, err
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "knee isometric right_corrected.csv", "knee isometric right_corrected.csv.provenance.json",
        "knee isometric right_corrected_reps.csv",
        "knee isometric right_corrected_reps.csv.provenance.json"]
    page = fs.cat_file(f"{b}/reports/knee isometric right_report.html").decode()
    assert "knee isometric right.csv" in page and "isocorrect-remote-" not in page
