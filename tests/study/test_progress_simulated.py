"""End to end on the virtual ergometer: one patient, the same muscle torque at two visits, the
joint centre aligned 4 cm apart on a 40 cm arm. `simulate` writes each visit, `apply` corrects
each with its own calibration and a session key naming its day (`--session`), and
`progress` must call the raw drop a change and the corrected values none, saying that the
correction changed the call."""

from __future__ import annotations

import json

import pytest

from _cli import run

VISITS = {"2025-01-10": ("0.01",), "2025-07-10": ("0.11",)}
TRUE_PHI = "180"  # the joint centre straight behind the axis at full extension (model frame)


@pytest.fixture(scope="module")
def corrected(tmp_path_factory):
    from isocorrect.cli.main import main

    root = tmp_path_factory.mktemp("simulated_visits")
    for day, (E,) in VISITS.items():
        raw = root / f"{day}.csv"
        try:
            main(["-q", "simulate", "--protocol", "isokinetic", "--speed-dps", "60",
                  "--torque-nm", "150", "--profile", "physiological", "--contraction",
                  "concentric", "--reps", "3", "--effects", "offset", "--set", f"E={E}",
                  "--set", f"phi_deg={TRUE_PHI}", "--noise-nm", "0.5", "--seed", "3",
                  "-o", str(raw)])
        except SystemExit as exc:
            assert exc.code == 0
        try:
            main(["-q", "apply", str(raw), "--E", E, "--phi-deg", TRUE_PHI, "--arm-length-cm",
                  "40", "--E-sd", "0.005", "--phi-sd-deg", "4", "--gravity", "none",
                  "--session", day, "--out", str(root / "out" / day) + "/"])
        except SystemExit as exc:
            assert exc.code == 0
    return root / "out"


def test_the_set_up_change_is_the_raw_change_and_the_corrected_one_is_none(corrected, capsys):
    code, out, err = run(["progress", corrected, "--patient", "--json", "--side",
                          "2025-01-10=right", "--side", "2025-07-10=right"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert [v["visit"] for v in doc["visits"]] == list(VISITS)
    rows = [r for r in doc["changes"] if r["measure"] == "peak_torque"]
    assert rows and {r["muscle"] for r in rows} <= {"extensor", "flexor"}
    assert {r["side"] for r in rows} == {"right"}
    for r in rows:
        assert r["call"] == "no detectable change", r
        assert abs(r["change_raw_pct"]) > 3.0 and abs(r["change_pct"]) < 1.0, r
        assert r["change_lo"] < 0 < r["change_hi"]
    assert any(r["call_changed"] and r["call_raw"] != "no detectable change" for r in rows)
    assert doc["call_changes"] and "the set-up, not the patient" in doc["call_changes"][0]
    # work is over the joint's excursion, which the set-up changes: said, not corrected
    work = [r for r in doc["changes"] if r["measure"] == "work"]
    assert work and all(r["change_pct"] == pytest.approx(r["change_raw_pct"], abs=0.5)
                        for r in work)
    assert "progress.work_range" in doc["note_codes"]
    assert all("part of a work change may be the set-up" in r["reason"] for r in work)
