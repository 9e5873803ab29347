"""Ratios pair the peaks of one test session: an H:Q one side's session, LSI and deficit the two
sides' sessions of one test day; never two days. Checked on variants of the real exports
(dates changed in CON-TREX headers, sides swapped, copies under other names), written to
tmp_path; the expected values are read from the per-repetition tables with the csv module,
the dates and sides from the headers' bytes, not through the library."""

from __future__ import annotations

import csv
import json
import re
import shutil
from pathlib import Path

import pytest

from _cli import run
from isocorrect.io.identity import identity, identity_from_comments, parse_date, parse_time

pd = pytest.importorskip("pandas")

CALIBRATION = ["--E", "0.05", "--phi-deg", "90", "--arm-length-cm", "40", "--E-sd", "0.01",
               "--phi-sd-deg", "8"]
UNDATED = "no test date: paired only within the files given together"


# --- variants of the real files, in tmp_path ------------------------------------------------

def _header_value(data: bytes, key: bytes) -> str:
    m = re.search(rb"^" + re.escape(key) + rb"\t([^\r\n]*)", data, flags=re.M)
    assert m, key
    return m[1].decode("cp1252")


def contrex_header(path: Path) -> dict:
    """Date (ISO), time and side of a CON-TREX file, from its bytes."""
    data = path.read_bytes()
    d, mo, y = re.split(r"[./]", _header_value(data, b"date (dd/mm/yyyy)").strip())
    side = _header_value(data, b"side").split("\t")[-1].strip().lower()
    time = _header_value(data, b"time (hh/mm/ss)").strip().replace(".", ":")
    return {"test_date": f"{y}-{int(mo):02d}-{int(d):02d}", "test_time": time, "side": side}


def contrex_variant(src: Path, dest: Path, *, date: str | None = None,
                    side: str | None = None, time: str | None = None) -> Path:
    """A copy of a CON-TREX file with its header's date (dd.mm.yyyy), time or side changed."""
    data = src.read_bytes()
    if date is not None:
        data, n = re.subn(rb"^(date \(dd/mm/yyyy\)\t)[^\r\n]*", rb"\g<1>" + date.encode(),
                          data, count=1, flags=re.M)
        assert n == 1
    if time is not None:
        data, n = re.subn(rb"^(time \(hh/mm/ss\)\t)[^\r\n]*", rb"\g<1>" + time.encode(),
                          data, count=1, flags=re.M)
        assert n == 1
    if side is not None:
        code = b"1" if side == "left" else b"0"
        data, n = re.subn(rb"^side\t[^\r\n]*", b"side\t" + code + b"\t" + side.encode(), data,
                          count=1, flags=re.M)
        assert n == 1
    dest.parent.mkdir(parents=True, exist_ok=True)
    dest.write_bytes(data)
    return dest


def own_peaks(reps_csv: Path) -> dict:
    """(speed, direction) → the largest corrected concentric peak of one output's set (an effort
    after the set left out), read with csv."""
    out: dict = {}
    with open(reps_csv, encoding="utf-8", newline="") as fh:
        rows = csv.DictReader(line for line in fh if not line.startswith("#"))
        for r in rows:
            if r["kind"] != "dynamic" or r["phase"] != "con" or r["mode"] not in ("con", "") \
                    or r.get("after_set", "0").lower() in ("1", "true"):  # not in the set
                continue
            if r.get("after_set", "").lower() in ("true", "1"):
                continue  # an effort after the set: not the set's, in no ratio
            s = abs(float(r["speed_dps"]))
            key = (float(round(s / 5) * 5 if s > 20 else round(s)), r["torque_direction"])
            out[key] = max(out.get(key, float("-inf")), float(r["peak_torque_nm"]))
    return out


def own_hq(reps_csv: Path) -> dict:
    """speed → the file's own conventional H:Q (knee: cw flexor / ccw extensor)."""
    p = own_peaks(reps_csv)
    return {s: p[(s, "cw")] / p[(s, "ccw")] for (s, d) in p if d == "ccw" and (s, "cw") in p}


def _apply(inputs, out, capsys, *extra):
    code, _, err = run(["-q", "apply", *inputs, *CALIBRATION, "--out", f"{out}/", *extra],
                       capsys)
    assert code == 0, err
    return out


def _summarize(folder, out, capsys, *extra):
    code, _, err = run(["summarize", folder, "-o", out, *extra], capsys)
    assert code == 0, err
    return pd.read_csv(out), pd.read_csv(Path(out).with_name(Path(out).stem + "_ratios.csv")), err


@pytest.fixture
def shifted_contrex(real_data, tmp_path):
    """The real CON-TREX folder, plus variants: CTM389 (left) moved to the next day, CTM914
    (left) moved to the later visit's day, CTM905 (right) with its side swapped to left."""
    src = tmp_path / "in"
    src.mkdir()
    for f in sorted((real_data / "contrex").glob("*.CTM")):
        shutil.copy(f, src / f.name)
    contrex_variant(real_data / "contrex" / "CTM389.CTM", src / "V389.CTM", date="22.08.2025")
    contrex_variant(real_data / "contrex" / "CTM914.CTM", src / "V914.CTM", date="21.08.2025",
                    time="17.20.00")
    contrex_variant(real_data / "contrex" / "CTM905.CTM", src / "V905.CTM", side="left",
                    date="30.10.2024")
    return src


# --- the identity -----------------------------------------------------------------------------

@pytest.mark.parametrize("text, iso", [("21.08.2025", "2025-08-21"), ("1/2/2024", "2024-02-01"),
                                       ("2024-10-29", "2024-10-29"), ("00/00/0000", None),
                                       ("31.13.2025", None), ("", None), (None, None)])
def test_dates_are_read_day_first_or_iso(text, iso):
    assert parse_date(text) == iso


@pytest.mark.parametrize("text, hms", [("16.30.31", "16:30:31"), ("13:44:38", "13:44:38"),
                                       ("10_38_18 AM", "10:38:18"), ("12_05_00 AM", "00:05:00"),
                                       ("1_05_00 PM", "13:05:00"), ("12:00:00 PM", "12:00:00"),
                                       ("25.00.00", None), ("13_00_00 PM", None), ("x", None)])
def test_times_are_read_as_24_hours(text, hms):
    assert parse_time(text) == hms


def test_a_plain_table_names_its_session_in_comments():
    named = identity_from_comments(["# test_date: 21.08.2025", "#side = Left", "# set: 3",
                                    "# session: visit-2", "# subject: Someone"])
    ses = identity(**named)
    assert ses["test_date"] == "2025-08-21" and ses["side"] == "left" and ses["set"] == 3
    assert ses["key"] == "visit-2" and "Someone" not in json.dumps(ses)


def test_every_contrex_file_gives_its_header_date_time_and_side(real_data, tmp_path):
    from isocorrect.io.readers import read_session

    files = sorted((real_data / "contrex").glob("*.CTM"))
    files.append(contrex_variant(files[0], tmp_path / "v.CTM", date="03.01.2026",
                                 time="08:05:09", side="left"))
    for f in files:
        ses = read_session(f).metadata["session"]
        want = contrex_header(f)
        assert {k: ses[k] for k in want} == want, f.name
        assert ses["joint"] == "knee" and ses["speeds_dps"], f.name
    assert read_session(files[-1]).metadata["session"]["test_date"] == "2026-01-03"


def test_every_cybex_file_gives_its_name_time_side_and_set(real_data, tmp_path):
    from isocorrect.io.readers import read_session

    files = sorted((real_data / "cybex").glob("*.csv"))
    pm = tmp_path / "Someone 1_05_00 PM 60 4 Left 3.csv"
    shutil.copy(files[0], pm)
    for f in [*files, pm]:
        m = re.match(r".*?(\d+)_(\d+)_(\d+) (AM|PM) \S+ \d+ (Left|Right) (\d+)\.csv$", f.name)
        h = int(m[1]) % 12 + (12 if m[4] == "PM" else 0)
        ses = read_session(f).metadata["session"]
        assert ses["test_time"] == f"{h:02d}:{m[2]}:{m[3]}" and ses["test_date"] is None
        assert ses["side"] == m[5].lower() and ses["set"] == int(m[6]) and ses["joint"] == "knee"
        assert "Someone" not in json.dumps(ses) and "Tim" not in json.dumps(ses)


# --- the pairing rule, through apply and summarize -------------------------------------------

@pytest.mark.slow
def test_no_ratio_pairs_two_test_days_and_each_session_has_its_own_hq(shifted_contrex,
                                                                      tmp_path, capsys):
    out = _apply([shifted_contrex], tmp_path / "out", capsys)
    df, ratios, _ = _summarize(out, tmp_path / "o.csv", capsys)
    header = {f.name: contrex_header(f) for f in shifted_contrex.glob("*.CTM")}
    assert set(df["source"]) == set(header)
    # every row says its file's side and day, as the header does
    for src, g in df.groupby("source"):
        assert set(g["side"]) == {header[src]["side"]}, src
        assert set(g["test_date"]) == {header[src]["test_date"]}, src
    assert not ratios.empty
    for _, r in ratios.iterrows():
        a, b = header[r["numerator"]], header[r["denominator"]]
        assert a["test_date"] == b["test_date"] == r["test_date"], r.to_dict()
        if r["measure"].startswith("hq"):  # one session: one file here (each its own time)
            assert r["numerator"] == r["denominator"] and r["side"] == a["side"]
            assert r["test_time"] == a["test_time"]
        else:
            assert {a["side"], b["side"]} == {"left", "right"}
    # each session's H:Q is its own file's ratio, whatever the other files hold
    hq = ratios[ratios.measure == "hq_conventional"]
    for src in header:
        for speed, value in own_hq(out / (Path(src).stem + "_corrected_reps.csv")).items():
            row = hq[(hq.numerator == src) & (hq.speed_dps == speed)]
            assert len(row) == 1, (src, speed)
            assert row["corrected"].iloc[0] == pytest.approx(value, rel=1e-5), (src, speed)
    # the moved files find no partner: V389 alone on its day, V905 (now left) alone on its own
    lonely = ratios[ratios.measure == "lsi"]
    assert not lonely[lonely.numerator.isin(["V389.CTM", "V905.CTM"])
                      | lonely.denominator.isin(["V389.CTM", "V905.CTM"])].shape[0]


@pytest.mark.slow
def test_summarize_on_the_real_contrex_outputs_gives_sides_hq_and_lsi_per_speed_and_day(
        real_data, tmp_path, capsys):
    src = real_data / "contrex"
    out = _apply([src], tmp_path / "out", capsys)
    df, ratios, _ = _summarize(out, tmp_path / "o.csv", capsys)
    header = {f.name: contrex_header(f) for f in src.glob("*.CTM")}
    assert set(df["side"]) == {"left", "right"} and "unknown" not in set(df["side"])
    assert set(ratios["side"]) <= {"left", "right"} and set(ratios["test_date"]) == \
        {h["test_date"] for h in header.values()}
    # expected pairs, from the headers and the per-repetition tables alone
    peaks = {n: own_peaks(out / (Path(n).stem + "_corrected_reps.csv")) for n in header}
    want_hq = {(h["test_date"], h["side"], s) for n, h in header.items()
               for s in own_hq(out / (Path(n).stem + "_corrected_reps.csv"))}
    got_hq = {(r.test_date, r.side, r.speed_dps) for r in
              ratios[ratios.measure == "hq_conventional"].itertuples()}
    assert got_hq == want_hq and len(want_hq) >= 5
    want_lsi = {}
    for day in {h["test_date"] for h in header.values()}:
        best: dict = {}
        for n, h in header.items():
            if h["test_date"] != day:
                continue
            for (s, d), v in peaks[n].items():
                k = (s, d, h["side"])
                best[k] = max(best.get(k, float("-inf")), v)
        for (s, d, side), v in best.items():
            if side == "left" and (s, d, "right") in best:
                other = best[(s, d, "right")]
                want_lsi[(day, s, {"ccw": "extensor", "cw": "flexor"}[d])] = \
                    100 * min(v, other) / max(v, other)
    lsi = ratios[(ratios.measure == "lsi") & ratios.contraction.eq("con")]
    got_lsi = {(r.test_date, r.speed_dps, r.muscle): r.corrected for r in lsi.itertuples()}
    assert set(got_lsi) == set(want_lsi) and {d for d, _, _ in want_lsi} == \
        {"2024-10-29", "2025-08-21"}
    for k, v in want_lsi.items():
        assert got_lsi[k] == pytest.approx(v, rel=1e-5), k


def test_the_same_input_under_two_names_is_counted_once(real_data, tmp_path, capsys):
    src = tmp_path / "in"
    src.mkdir()
    for n in ("CTM905.CTM", "CTM914.CTM"):
        shutil.copy(real_data / "contrex" / n, src / n)
    shutil.copy(real_data / "contrex" / "CTM914.CTM", src / "copy of left.CTM")
    out = _apply([src], tmp_path / "out", capsys)
    df, ratios, err = _summarize(out, tmp_path / "o.csv", capsys)
    once = _apply([src / "CTM905.CTM", src / "CTM914.CTM"], tmp_path / "once", capsys)
    df1, ratios1, _ = _summarize(once, tmp_path / "o1.csv", capsys)
    assert df["input_sha256"].value_counts().max() == df1["input_sha256"].value_counts().max()
    assert len(df) == len(df1) and set(df["source"]) == {"CTM905.CTM", "CTM914.CTM"}
    assert ratios.drop(columns=["tool_version"]).equals(ratios1.drop(columns=["tool_version"]))
    assert "copy of left.CTM is the same input as CTM914.CTM" in err and "counted once" in err
    prov = json.loads((tmp_path / "o.csv.provenance.json").read_text(encoding="utf-8"))
    assert any("counted once" in n for n in prov["notes"])


def _cybex_pair(real_data, tmp_path):
    """A left file and its copy renamed to the right side (the side comes from the name), one
    blank line longer (another input, not a duplicate)."""
    left = next((real_data / "cybex").glob("* 60 5 Left 1.csv"))
    a = tmp_path / "pair" / left.name.replace(left.name.split(" ")[0], "Subj", 1)
    b = a.with_name(a.name.replace("Left", "Right"))
    a.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(left, a)
    b.write_bytes(left.read_bytes() + b"\n")
    return a, b


def test_undated_files_pair_only_within_one_command_and_say_so(real_data, tmp_path, capsys):
    a, b = _cybex_pair(real_data, tmp_path)
    # one command, one folder of outputs: the two sides pair, with the note
    both = _apply([a, b], tmp_path / "both", capsys)
    _, ratios, err = _summarize(both, tmp_path / "b.csv", capsys)
    lsi = ratios[ratios.measure == "lsi"]
    assert not lsi.empty and lsi["note"].str.contains(UNDATED).all()
    assert set(lsi["test_date"]) == {"unknown"} and UNDATED in err
    hq = ratios[ratios.measure == "hq_conventional"]
    assert len(hq) == 2 and (hq.numerator == hq.denominator).all()
    # two session keys (two days given with --session): never paired, no undated note
    keyed = tmp_path / "keyed"
    _apply([a], keyed / "x", capsys, "--session", "2024-01-01")
    _apply([b], keyed / "x", capsys, "--session", "2024-02-01")
    _, r2, err2 = _summarize(keyed, tmp_path / "k.csv", capsys)
    assert r2[r2.measure == "lsi"].empty and UNDATED not in err2
    assert set(r2["session_key"]) == {"2024-01-01", "2024-02-01"}
    # one key for both: paired as one day, without the note
    same = tmp_path / "same"
    _apply([a], same / "x", capsys, "--session", "visit-1")
    _apply([b], same / "x", capsys, "--session", "visit-1")
    _, r3, err3 = _summarize(same, tmp_path / "s.csv", capsys)
    l3 = r3[r3.measure == "lsi"]
    assert not l3.empty and set(l3["session_key"]) == {"visit-1"}
    assert set(l3["note"]) == {"none"} and UNDATED not in err3
    assert l3["corrected"].tolist() == pytest.approx(lsi["corrected"].tolist(), rel=1e-9)


@pytest.mark.slow
def test_a_report_pairs_one_session_and_one_day_and_says_when_undated(real_data, tmp_path):
    from isocorrect.correct import ApplySettings
    from isocorrect.report.session import correct_one, write_reports
    from isocorrect.study.ratios import subject_ratios

    st = ApplySettings(params={"E": 0.05, "phi_deg": 90.0, "arm_length_m": 0.4},
                       sd={"E": 0.01, "phi_deg": 8.0})
    src = tmp_path / "in"
    names = ("CTM380.CTM", "CTM905.CTM", "CTM914.CTM")
    for n in names:
        contrex_variant(real_data / "contrex" / n, src / n)
    sessions = [correct_one(src / n, st) for n in names]
    rows = subject_ratios([s.peaks for s in sessions])
    hq = {r["numerator"]: r for r in rows if r["measure"] == "hq_conventional"}
    assert set(hq) == set(names) and all(r["denominator"] == n for n, r in hq.items())
    for s in sessions:  # each H:Q from its own file's peaks, as the repetition table gives them
        reps = s.result.reps
        con = reps[(reps.kind == "dynamic") & (reps.phase == "con") & (reps.speed_dps.abs() > 55)]
        want = con[con.torque_direction == "cw"].peak_torque_nm.max() / \
            con[con.torque_direction == "ccw"].peak_torque_nm.max()
        assert hq[s.peaks.source]["corrected"] == pytest.approx(want, rel=1e-9)
    lsi = [r for r in rows if r["measure"] == "lsi"]
    assert lsi and all({r["numerator"], r["denominator"]} == {"CTM905.CTM", "CTM914.CTM"}
                       for r in lsi)  # CTM380 (the other day) pairs with nothing
    pages = write_reports([src / n for n in names], st, tmp_path / "rep")
    text = {p.name: p.read_text(encoding="utf-8") for p in pages}
    assert "2025-08-21" in text["CTM380_report.html"] and UNDATED not in text["CTM380_report.html"]
    assert "No ratio" not in text["CTM905_report.html"]
    a, b = _cybex_pair(real_data, tmp_path)
    (cy,) = [p for p in write_reports([a, b], st, tmp_path / "cy") if "Left" in p.name]
    assert UNDATED in cy.read_text(encoding="utf-8")


def test_outputs_without_a_side_are_told_with_the_option_that_gives_it(root, tmp_path, capsys):
    sample = root / "sample_data" / "knee_60dps.csv"
    out = _apply([sample], tmp_path / "out", capsys)
    df, ratios, err = _summarize(out, tmp_path / "o.csv", capsys)
    assert set(df["side"]) == {"unknown"}
    assert "1 output(s) give no side (first: knee_60dps.csv)" in err and "--side" in err
    _, _, err2 = _summarize(out, tmp_path / "o2.csv", capsys, "--side", "knee_60dps=left")
    assert "give no side" not in err2


@pytest.mark.slow
def test_report_session_key_names_the_day_of_undated_files(real_data, tmp_path, capsys):
    a, b = _cybex_pair(real_data, tmp_path)
    code, out, err = run(["-q", "report", a, b, *CALIBRATION, "--session", "visit-1",
                          "--out", tmp_path / "rep"], capsys)
    assert code == 0, err
    (left,) = [Path(p) for p in out.splitlines() if "Left" in p]
    text = left.read_text(encoding="utf-8")
    assert "visit-1" in text and UNDATED not in text and "Limb symmetry index" in text
    code, _, err = run(["report", a, *CALIBRATION, "--session", " ", "--out", tmp_path / "r2"],
                       capsys)
    assert code == 2 and "--session" in err


def test_an_undated_files_own_hq_carries_no_pairing_note_but_two_files_do():
    from isocorrect.study.peaks import FilePeaks, Peak
    from isocorrect.study.ratios import subject_ratios

    def fp(name, side, peaks, **ses):
        return FilePeaks(source=name, side=side, joint="knee", subject="s", calibration_id="c",
                         level=0.95, peaks=[Peak(60.0, d, m, c, v, 1.0, v, 1.0)
                                            for d, m, c, v in peaks], session=ses)

    own = fp("a.csv", "left", [("ccw", "extensor", "con", 200.0), ("cw", "flexor", "con", 110.0)])
    ecc = fp("b.csv", "left", [("cw", "flexor", "ecc", 190.0)])
    rows = subject_ratios([own, ecc])
    conv = next(r for r in rows if r["measure"] == "hq_conventional")
    func = next(r for r in rows if r["measure"] == "hq_functional")
    assert conv["corrected"] == pytest.approx(0.55) and not conv.get("note")
    assert func["corrected"] == pytest.approx(0.95) and func["note"] == UNDATED
    # the same files on two dates: the functional H:Q pairs nothing any more
    dated = [fp("a.csv", "left", [(p.direction, p.muscle, p.contraction, p.corrected_nm)
                                  for p in own.peaks], test_date="2025-01-01"),
             fp("b.csv", "left", [("cw", "flexor", "ecc", 190.0)], test_date="2025-01-02")]
    assert [r["measure"] for r in subject_ratios(dated)] == ["hq_conventional"]
    # the other side on another day: no LSI; on the same day: one, dated, without a note
    right = fp("c.csv", "right", [("ccw", "extensor", "con", 250.0)], test_date="2025-01-02")
    assert not [r for r in subject_ratios([dated[0], right]) if r["measure"] == "lsi"]
    # right's day holds only the left's eccentric flexor: nothing to compare with its extensor
    assert not [r for r in subject_ratios([*dated, right]) if r["measure"] == "lsi"]
    same = fp("c.csv", "right", [("ccw", "extensor", "con", 250.0)], test_date="2025-01-01")
    (row,) = [r for r in subject_ratios([dated[0], same]) if r["measure"] == "lsi"]
    assert row["corrected"] == pytest.approx(80.0) and row["test_date"] == "2025-01-01"
    assert not row.get("note")


def test_a_contrex_header_without_date_lines_gives_its_system_time(real_data, tmp_path):
    from isocorrect.io.readers import read_session

    data = (real_data / "contrex" / "CTM905.CTM").read_bytes()
    data = re.sub(rb"^(date \(dd/mm/yyyy\)|time \(hh/mm/ss\))\t[^\r\n]*\r?\n", b"", data,
                  flags=re.M)
    stamp = _header_value(data, b"time(system)").split()
    p = tmp_path / "nodate.CTM"
    p.write_bytes(data)
    ses = read_session(p).metadata["session"]
    d, m, y = re.split(r"[./]", stamp[0])
    assert ses["test_date"] == f"{y}-{int(m):02d}-{int(d):02d}"
    assert ses["test_time"] == stamp[1].replace(".", ":")


def test_an_output_read_back_keeps_the_session_its_provenance_records(real_data, tmp_path,
                                                                      capsys):
    first = _apply([real_data / "contrex" / "CTM914.CTM"], tmp_path / "a", capsys)
    again = _apply([first / "CTM914_corrected.csv"], tmp_path / "b", capsys, "--session", "v2")
    rec = json.loads((first / "CTM914_corrected_reps.csv.provenance.json").read_text())
    rec2 = json.loads((again / "CTM914_corrected_corrected_reps.csv.provenance.json")
                      .read_text())
    want = contrex_header(real_data / "contrex" / "CTM914.CTM")
    assert {k: rec["session"][k] for k in want} == want and rec["session"]["key"] is None
    assert rec2["session"] == rec["session"] | {"key": "v2"}


@pytest.mark.parametrize("frame, joint", [(None, "knee"), ("knee", "knee"), ("ankle", "ankle"),
                                          ("elbow", "elbow"), ("-1,0", None)])
def test_a_cybex_session_names_the_joint_its_angle_frame_names(real_data, frame, joint):
    """Without a frame a Cybex export is read as a knee test; with another joint's frame its
    session says that joint (and pairs with that joint's files), never the knee."""
    from isocorrect.io.readers import read_session

    s = read_session(real_data / "cybex" / "Tim 10_59_09 AM 60 5 Left 1.csv", angle_frame=frame)
    assert s.metadata["session"]["joint"] == joint
