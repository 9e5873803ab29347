"""On the real exports, `apply` reports per-repetition raw peak torque, its angle and the
arm velocity there that agree with an independent reading of the same file written here
(the standard-library csv module and plain Python, in the file's own units and frame)."""

import csv
import json
import math

import pytest

from isocorrect.cli.main import main

FT_LBF_NM = 0.3048 * 4.4482216152605  # 1 ft·lbf in N·m, from the definitions of ft and lbf


def run_apply(path, capsys):
    with pytest.raises(SystemExit) as ex:
        main(["apply", str(path), "--E", "0.05", "--phi-deg", "90", "--gravity", "perfect",
              "--json"])
    out, err = capsys.readouterr()
    assert ex.value.code == 0, err
    return json.loads(out)


def movements_from_rows(rows, speed_target):
    """Active rows (status 1) grouped into runs of one speed sign near the programmed speed."""
    runs, cur, sign = [], [], 0
    for r in rows:
        s = math.copysign(1, r["speed"]) if abs(r["speed"]) > 5 else 0
        if r["status"] == 1 and s != 0 and s == sign:
            cur.append(r)
            continue
        if cur:
            runs.append(cur)
        cur, sign = ([r], s) if (r["status"] == 1 and s != 0) else ([], 0)
    if cur:
        runs.append(cur)
    keep = []
    for run in runs:
        speeds = sorted(abs(r["speed"]) for r in run)
        if len(run) > 20 and abs(speeds[len(speeds) // 2] - speed_target) < 0.15 * speed_target:
            keep.append(run)
    return keep


def tolerance(peak_nm):
    """The reported peak is read on a 0.1 s smooth of the same samples: within the noise."""
    return max(1.5, 0.015 * peak_nm)


def peak_of(run):
    """Peak torque, and the samples near it: (time, torque, position, |speed|) rows.

    On a flat top the angle of the single highest sample is not defined better than the
    plateau, so the reported angle must lie among the samples within tolerance of the peak.
    """
    peak = max(r["torque_nm"] for r in run)
    near = [(r["time"], r["torque_nm"], r["position"], abs(r["speed"])) for r in run
            if r["torque_nm"] >= peak - tolerance(peak)]
    best = max(run, key=lambda r: r["torque_nm"])
    return {"time": best["time"], "peak": peak, "near": near,
            "by_time": {round(r["time"], 4): r for r in run}}


def match(reps, t_peak):
    """The reported movement whose raw peak is closest in time."""
    return min(reps, key=lambda r: abs(r["time_of_peak_raw_s"] - t_peak))


def check(doc, expected):
    # the set's movements (at the programmed speed); an effort after the set is scored apart
    reps = [r for r in doc["repetitions"] if not r.get("after_set")]
    assert len(reps) == len(expected)
    for e in expected:
        r = match(reps, e["time"])
        assert r["peak_torque_raw_nm"] == pytest.approx(e["peak"], abs=tolerance(e["peak"]))
        # the reported peak sample is one of the file's near-peak samples ...
        near_times = [n[0] for n in e["near"]]
        assert min(near_times) - 0.02 <= r["time_of_peak_raw_s"] <= max(near_times) + 0.02
        # ... and its angle and velocity are that sample's, in the file's frame and units
        sample = e["by_time"].get(round(r["time_of_peak_raw_s"], 4))
        assert sample is not None
        assert r["angle_of_peak_raw_file_deg"] == pytest.approx(sample["position"], abs=0.01)
        assert abs(r["velocity_at_peak_raw_dps"]) == pytest.approx(abs(sample["speed"]),
                                                                    abs=0.01)


def test_cybex_crc_newton_metres(real_data, capsys):
    path = real_data / "cybex" / "CRC 10_38_18 AM 60 4 Right 10.csv"
    with open(path, newline="") as fh:
        rows = [{"status": int(r["Status"]), "time": float(r["Time(Seconds)"]),
                 "position": float(r["Position(Degrees)"]),
                 "torque_nm": float(r["Torque(Newton-Meters)"]),
                 "speed": float(r["Speed(deg/sec)"])} for r in csv.DictReader(fh)]
    expected = [peak_of(run) for run in movements_from_rows(rows, 60.0)]
    assert len(expected) == 4  # 4 repetitions at 60 °/s; the fast returns are not tests
    check(run_apply(path, capsys), expected)


def test_cybex_tim_foot_pounds(real_data, capsys):
    path = real_data / "cybex" / "Tim 10_59_09 AM 60 5 Left 1.csv"
    with open(path, newline="") as fh:
        rows = [{"status": int(r["Status"]), "time": float(r["Time(Seconds)"]),
                 "position": float(r["Position(Degrees)"]),
                 "torque_nm": float(r["Torque(Foot-Pounds)"]) * FT_LBF_NM,
                 "speed": float(r["Speed(d/s)"]), "half": r["End Pnt 0"]}
                for r in csv.DictReader(fh)]
    rows = rows[:-1]  # the final all-zero row
    expected = []
    for half in sorted({r["half"] for r in rows}):
        active = [r for r in rows if r["half"] == half and r["status"] == 1
                  and abs(r["speed"]) > 5]
        if len(active) > 20:
            expected.append(peak_of(active))
    assert len(expected) == 10  # 5 repetitions, extension and flexion each
    check(run_apply(path, capsys), expected)


def test_contrex_ctm(real_data, capsys):
    path = real_data / "contrex" / "CTM380.CTM"
    text = path.read_bytes().decode("cp1252")
    lines = text.splitlines()
    starts = {}
    for ln in lines:
        for key in ("move 1", "move 2"):
            if ln.startswith(key + "\t"):
                starts[key] = [int(x) for x in ln.split("\t")[1:] if x.strip()]
    data = []
    for ln in lines[lines.index("[data]") + 1:]:
        parts = ln.split("\t")
        if len(parts) == 3:
            data.append([float(x) for x in parts])
    if data and all(v == 0 for v in data[-1]):
        data.pop()
    fs = 256.0
    bounds = sorted(starts["move 1"] + starts["move 2"])
    expected = []
    for a, b in zip(bounds[:-1], bounds[1:]):  # each movement: from its start marker to the next
        seg = [(i, *data[i]) for i in range(a, min(b, len(data)))]
        moving = [s for s in seg if abs(s[2]) > 5]
        direction = math.copysign(1, sum(s[2] for s in moving))  # extension positive speed
        expected.append(peak_of([{"time": i / fs, "torque_nm": direction * trq,
                                  "position": ang, "speed": spd} for i, trq, spd, ang in moving]))
    assert len(expected) == 6  # 3 repetitions, concentric extension and flexion
    check(run_apply(path, capsys), expected)
