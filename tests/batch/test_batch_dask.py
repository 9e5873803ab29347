"""Batches on a Dask cluster give the same outputs as the local pool, byte for byte (apart from
the dates in the provenance), with the same resume rule and isolated failures."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from _cli import run

pytest.importorskip("distributed")

OPTS = ["--E", "0.06", "--phi-deg", "100", "--arm-length-cm", "40", "--noise-nm", "0.5"]
DATES = ("created_utc", "created", "date", "written_utc")


def _clinic(root: Path) -> Path:
    from isocorrect.physics.simulation import simulate

    for i, name in enumerate(["A/left.csv", "A/right.csv", "B/one.csv", "two.csv"]):
        p = root / name
        p.parent.mkdir(parents=True, exist_ok=True)
        simulate("offset", params=dict(E=0.06, phi_deg=100), speeds_dps=[60.0 + 30 * i],
                 torques_nm=[100.0], reps=2, noise_nm=0.5, seed=i).to_csv(p, index=False)
    (root / "A" / "broken.csv").write_text("time_s,angle_deg\n0,1\nx,2\n")
    return root


def _undated(doc):
    if isinstance(doc, dict):
        return {k: _undated(v) for k, v in doc.items() if k not in DATES}
    if isinstance(doc, list):
        return [_undated(v) for v in doc]
    return doc


def _tree(out: Path) -> dict[str, object]:
    files = {}
    for p in sorted(out.rglob("*")):
        if not p.is_file() or p.name.startswith("."):
            continue
        rel = str(p.relative_to(out))
        if rel.endswith(".json"):
            files[rel] = _undated(json.loads(p.read_text(encoding="utf-8")))
        else:
            files[rel] = p.read_bytes()
    return files


@pytest.mark.slow
def test_a_local_cluster_batch_equals_the_local_batch(tmp_path, capsys):
    src = _clinic(tmp_path / "in")
    code_a, out_a, err_a = run(["apply", src, *OPTS, "--out", tmp_path / "pool", "--workers",
                                "2", "--json"], capsys)
    code_b, out_b, err_b = run(["apply", src, *OPTS, "--out", tmp_path / "dask", "--workers",
                                "2", "--scheduler", "local", "--json"], capsys)
    assert code_a == code_b == 1, (err_a, err_b)  # the broken file fails in both, alone
    a, b = _tree(tmp_path / "pool"), _tree(tmp_path / "dask")
    assert len(a) == 16 and a.keys() == b.keys()  # 4 files × 2 tables × (table + sidecar)
    for k in a:
        assert a[k] == b[k], k
    status_a = {f["file"]: f["status"] for f in json.loads(out_a)["files"]}
    status_b = {f["file"]: f["status"] for f in json.loads(out_b)["files"]}
    assert status_a == status_b and list(status_b.values()).count("failed") == 1
    # the same resume rule: run again on the cluster, every finished file is skipped
    code, out, err = run(["apply", src, *OPTS, "--out", tmp_path / "dask", "--workers", "2",
                          "--scheduler", "local", "--json"], capsys)
    statuses = [f["status"] for f in json.loads(out)["files"]]
    assert statuses.count("skipped") == 4 and statuses.count("failed") == 1, err
    assert _tree(tmp_path / "dask") == b


@pytest.mark.parametrize("bad", ["nowhere", "localhost:8786"])
def test_a_scheduler_that_is_no_address_is_a_usage_error(tmp_path, capsys, bad):
    src = _clinic(tmp_path / "in")
    code, _, err = run(["apply", src, *OPTS, "--out", tmp_path / "o", "--scheduler", bad],
                       capsys)
    assert code == 2 and err.strip().count("\n") == 0 and "--scheduler" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_no_scheduler_answering_is_one_line(tmp_path, capsys):
    src = _clinic(tmp_path / "in")
    code, _, err = run(["apply", src, *OPTS, "--out", tmp_path / "o", "--scheduler",
                        "tcp://127.0.0.1:9"], capsys)
    assert code == 2 and "no Dask scheduler answers" in err and "Traceback" not in err
