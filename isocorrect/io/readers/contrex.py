"""CON-TREX MJ ``.CTM`` exports (verified against real exports, "human kinetics 1.7.5").

Layout: INI-like sections ``[Measurement]`` (sampling rate, sample count,
parameter names and units), ``[session]`` (the subject: PERSONAL), ``[Configuration]``
(side, program, speeds, ``gravity 0 off``), ``[SetUp]`` (``anatomical zero``,
movement limits ``mov1``/``mov2``), ``[markers by index]`` (``move 1``/``move 2``:
sample indices where each movement starts), ``[system strings]`` (``gravity 0``
… ``gravity 17``: 18 rows × 20 = 360 values, the machine's gravity table per
system degree in 0.1 N·m) and ``[data]`` (tab separated: torque N·m, speed °/s,
angle in anatomical degrees). cp1252, CRLF, decimal commas in the header but
points in the data, 256 Hz, a final all-zero row (dropped).

Conventions found in the files:

- The angle column counts knee extension positive with 0 at full extension
  (about −87 … −5 over the knee range), and speed = d angle/dt. That is the
  model frame already: the default frame is ``contrex-knee`` (α = angle) for
  knee patterns (``polv``/``knee`` in the pattern name) and for others too,
  with a warning when the pattern does not name the knee.
- Torque is signed in the same sense (concentric extension: torque and speed
  both positive), so it maps to the model frame with the frame's sign.
- The first samples of some files hold the angle −(anatomical zero) − 0.3
  (about −260°) before the arm position is valid: leading samples more than
  180° away from the rest of the file are dropped with a warning (sample
  times keep their original index / fs).
- Gravity table. System degree k (0…359) relates to the anatomical angle a by
  k = zero + a for a right side and k = zero − a for a left side (the rule
  of an open-source reader, docs/formats.md). Checked here against the passive CPM
  trial CTM387 (right; a 30 °/s passive extension, 2687 samples): the passive
  torque reads from about −2.5 N·m near 85° flexion to about −21 N·m near 15°,
  and the table at k = zero + a holds about −0.7 … +24 N·m over the same
  angles. Adding the table to the reading lowers the RMS of the passive-phase
  torque from 14.7 N·m to 7.9 N·m (subtracting it raises it to 26.7 N·m;
  shifting the table by ±4° changes the RMS by < 0.1 N·m). So for a right side
  the table is the passive weighing with the sign of a limb *lifted*:
  G_erg(α) = −table, and R − G_erg = R + table. The table is stored in the
  machine's rotation sense, which is reversed for a left side: on the left
  file (CTM389, no passive trial) its values are negative where the right ones
  are positive, so G_erg = +table there (R − table, "subtract for left"), the
  sign that makes G_erg the weight of a limb pulling into flexion. The left
  rule is checked by that physical sign only, not by a passive trial.
  ``Session.gravity_table`` is (α_deg model frame, G_erg N·m), ready for
  ``gravity_model=table`` (the reading model R = M − G_erg).
- ``gravity 0 off`` in [Configuration]: the data are not gravity corrected
  (``gravity_corrected`` False); ``gravity 1 on`` gives True.
- ``[session]`` holds the subject's name, birth date, sex, weight, height,
  operator: never put in the Session unless ``include_personal`` (then in
  ``metadata["personal"]``).
"""

from __future__ import annotations

import math

import numpy as np

from isocorrect.errors import InputError
from isocorrect.io.frames import get_frame
from isocorrect.io.identity import SESSION, identity, parse_date, parse_time
from isocorrect.io.readers._common import RawInput, assemble, cell_shape, check_time
from isocorrect.io.session import RATE_RANGE_HZ
from isocorrect.messages import warning


def _num(text: str) -> float | None:
    try:
        return float(text.strip().replace(",", "."))
    except (ValueError, AttributeError):
        return None


#: The mappings of the gravity table the side rules choose (see the module docstring).
RIGHT_RULE = "system degree = zero + angle, G_erg = −table"
LEFT_RULE = "system degree = zero − angle, G_erg = +table"


def table_mappings(table_nm: np.ndarray, zero_deg: float, frame) -> dict:
    """Every candidate mapping of a 360-value table to (α_deg model frame, G_erg N·m).

    System degree k relates to the anatomical angle a by k = zero + a or k = zero − a,
    and the table is the ergometer's gravity model G_erg with either sign: four
    candidates, keyed by their label (:data:`RIGHT_RULE` and :data:`LEFT_RULE` among them).
    """
    k = np.arange(360, dtype=float)
    out = {}
    for rel, a_anat in (("+", k - zero_deg), ("−", zero_deg - k)):
        a_anat = (a_anat + 180.0) % 360.0 - 180.0
        alpha_deg = np.degrees(frame.to_model_rad(a_anat))
        order = np.argsort(alpha_deg)
        for sign, word in ((-1.0, "−table"), (1.0, "+table")):
            g = sign * np.asarray(table_nm, dtype=float) * frame.sign
            out[f"system degree = zero {rel} angle, G_erg = {word}"] = (alpha_deg[order],
                                                                       g[order])
    return out


def parse_sections(text: str, name: str):
    """Sections → list of (line_no, key, [values]); plus the [data] lines with their numbers."""
    sections: dict[str, list] = {}
    data_lines: list[tuple[int, str]] | None = None
    current = None
    for i, ln in enumerate(text.splitlines(), start=1):
        s = ln.strip()
        if s.startswith("[") and s.endswith("]"):
            current = s[1:-1].strip().lower()
            if current == "data":
                data_lines = []
            else:
                sections.setdefault(current, [])
            continue
        if current == "data":
            if s:
                data_lines.append((i, ln))
            continue
        if current is None or not s:
            continue
        parts = ln.split("\t")
        sections[current].append((i, parts[0].strip().lower(), [p.strip() for p in parts[1:]]))
    return sections, data_lines


def _get(sections, sec, key):
    for _, k, vals in sections.get(sec, []):
        if k == key:
            return vals
    return None


def _line(sections, sec, key) -> int | None:
    for i, k, _ in sections.get(sec, []):
        if k == key:
            return i
    return None


def header_number(sections, sec: str, key: str, name, *, low=-math.inf, high=math.inf):
    """The first value of ``key`` in ``[sec]`` as a number (None when absent).

    Raises
    ------
    InputError
        The value is there but not a finite number within [low, high] (its line named).
    """
    vals = _get(sections, sec, key)
    if not vals or not vals[0].strip():
        return None
    x = _num(vals[0])
    if x is None or not math.isfinite(x) or not low <= x <= high:
        span = "" if (low, high) == (-math.inf, math.inf) else f" from {low:g} to {high:g}"
        raise InputError(f"[{sec}] {key}: {cell_shape(vals[0])}, not a finite number{span}",
                         path=name, line=_line(sections, sec, key))
    return x


def marker_indices(sections, key: str, name) -> list[int]:
    """The sample indices of ``[markers by index] key`` (whole numbers ≥ 0).

    Raises
    ------
    InputError
        A value that is not a whole number (its line named).
    """
    out = []
    for x in _get(sections, "markers by index", key) or []:
        if not x.strip():
            continue
        if not x.strip().isdigit():
            raise InputError(f"[markers by index] {key}: {cell_shape(x)}, not a sample "
                             "index", path=name, line=_line(sections, "markers by index", key))
        out.append(int(x))
    return out


def valid_positions(angle: np.ndarray, name) -> np.ndarray:
    """Samples whose angle is an arm position: within ±180° anatomical and within 180° of
    the file's median (the first samples may hold −(anatomical zero) − 0.3 before the
    position was read).

    Raises
    ------
    InputError
        No sample holds a valid position.
    """
    med = float(np.median(angle))
    ok = (np.abs(angle - med) <= 180.0) & (np.abs(angle) <= 180.0)
    if not ok.any():
        raise InputError(f"no sample holds a valid arm position (every angle is beyond "
                         f"±180°, e.g. {angle[0]:g}°): the position was never read",
                         path=name)
    return ok


def _sampling_rate(sections, name) -> float:
    """[Measurement] samplingrate, in Hz; an InputError when it is missing or out of range."""
    fs = header_number(sections, "measurement", "samplingrate", name, low=RATE_RANGE_HZ[0],
                       high=RATE_RANGE_HZ[1])
    if fs is None:
        raise InputError("CON-TREX file without a sampling rate ([Measurement] samplingrate)",
                         path=name)
    return fs


def _data_array(data_lines, name):
    """The [data] rows as an (n, 3) array (torque, speed, angle) and their line numbers."""
    rows = [ln.split("\t") for _, ln in data_lines]
    lines = np.array([i for i, _ in data_lines])
    lens = np.fromiter((len([c for c in r if c.strip()]) for r in rows), int, len(rows))
    bad = np.flatnonzero(lens != 3)
    if bad.size:
        i = int(bad[0])
        what = "the file looks truncated (last row cut short)" if i == len(rows) - 1 \
            else "a [data] row does not have 3 values"
        raise InputError(f"{what}: {lens[i]} values", path=name, line=int(lines[i]))
    import pandas as pd

    cells = pd.DataFrame([[c.strip() for c in r if c.strip()] for r in rows])
    arr = np.empty((len(rows), 3))
    for j in range(3):
        v = pd.to_numeric(cells[j].str.replace(",", ".", regex=False), errors="coerce")
        v = v.to_numpy(dtype=float)
        if np.isnan(v).any():
            i = int(np.flatnonzero(np.isnan(v))[0])
            raise InputError(f"not a number in [data] column {j + 1} "
                             f"({cell_shape(cells[j].iloc[i])})",
                             path=name, line=int(lines[i]), column=j + 1)
        if not np.isfinite(v).all():
            i = int(np.flatnonzero(~np.isfinite(v))[0])
            raise InputError(f"[data] column {j + 1} is not finite", path=name,
                             line=int(lines[i]), column=j + 1)
        arr[:, j] = v
    return arr, lines


def _metadata(sections, fs: float, name):
    """What the header says (never [session]): (metadata, side, anatomical zero in °,
    whether the machine's gravity correction was on)."""
    md: dict = {"vendor": "CON-TREX MJ", "sampling_rate_hz": fs}
    for key, sec, label in (("system name", "measurement", "system"),
                            ("software", "measurement", "software"),
                            ("name", "measurement", "protocol_name"),
                            ("date (dd/mm/yyyy)", "measurement", "date")):
        v = _get(sections, sec, key)
        if v:
            md[label] = v[0]
    side = _get(sections, "configuration", "side")
    side_name = None
    if side:
        side_name = (side[1] if len(side) > 1 else side[0]).strip().lower()
        md["side"] = side_name
    for key in ("pattern", "program"):
        v = _get(sections, "configuration", key)
        if v:
            md[key] = " ".join(x for x in v[1:] if x) or v[0]
    sp = _get(sections, "configuration", "speed")
    if sp:
        md["speeds_dps"] = [x for x in (_num(s) for s in sp) if x is not None]
    zero = header_number(sections, "setup", "anatomical zero", name, low=-360.0, high=360.0)
    md["anatomical_zero_deg"] = zero
    for key in ("mov1", "mov2", "end position"):
        v = _get(sections, "setup", key)
        if v and _num(v[0]) is not None:
            md[f"{key.replace(' ', '_')}_deg"] = _num(v[0])
    term = _get(sections, "configuration", "termination type") or []
    term_val = _get(sections, "configuration", "termination val") or []
    if any("repetition" in x.lower() for x in term) and term_val and _num(term_val[0]):
        md["termination_repetitions"] = int(_num(term_val[0]))
    grav = _get(sections, "configuration", "gravity")
    gravity_corrected = None
    if grav:
        flag = " ".join(grav).lower()
        gravity_corrected = False if ("off" in flag or grav[0] == "0") else True
        md["gravity_setting"] = " ".join(g for g in grav if g)
    return md, side_name, zero, gravity_corrected


def _when(sections, md: dict) -> tuple[str | None, str | None]:
    """The test's date and time (header text): the ``date``/``time`` lines, else the
    ``time(system)`` line (``21.8.2025 16.30.31``)."""
    stamp = ((_get(sections, "measurement", "time(system)") or [""])[0].split() + ["", ""])[:2]
    date = md.get("date") if parse_date(md.get("date")) else stamp[0]
    time = (_get(sections, "measurement", "time (hh/mm/ss)") or [None])[0]
    return date, time if parse_time(time) else stamp[1]


def _markers(sections, index: np.ndarray, md: dict, name) -> dict:
    """Movement markers → per-sample movement index (``rep_marker``, ``move``); the
    marker counts go into ``md``."""
    extra: dict = {}
    m1, m2 = marker_indices(sections, "move 1", name), marker_indices(sections, "move 2", name)
    if m1 or m2:
        starts = np.array(sorted(m1 + m2))
        kinds = np.array([1 if s in set(m1) else 2 for s in starts])
        pos = np.searchsorted(starts, index, side="right") - 1
        extra["rep_marker"] = pos.astype(int)
        extra["move"] = np.where(pos >= 0, kinds[np.maximum(pos, 0)], 0).astype(int)
        md["markers"] = {"move 1": m1, "move 2": m2}
        md["repetitions"] = min(len(m1), len(m2)) if m1 and m2 else max(len(m1), len(m2))
        md["movements"] = len(starts)
    return extra


def _gravity_table(sections, zero, frame, side_name, md: dict, warnings: list[str]):
    """The machine's gravity table → (α_deg model frame, G_erg N·m) by the side's rule, and
    every candidate mapping; (None, None) when the file has none."""
    # gravity table: system degree k, 0.1 N·m, → (α_deg model frame, G_erg = −table)
    table_vals = []
    for r in range(18):
        v = _get(sections, "system strings", f"gravity {r}")
        if v is None:
            table_vals = []
            break
        table_vals.extend(_num(x) or 0.0 for x in v if x.strip())
    gravity_table = candidates = None
    if len(table_vals) == 360 and zero is not None and any(table_vals):
        candidates = table_mappings(np.asarray(table_vals) * 0.1, zero, frame)
        rule = RIGHT_RULE if side_name != "left" else LEFT_RULE
        gravity_table = candidates[rule]
        md["gravity_table_note"] = (
            f"the machine's per-degree passive weighing mapped as {rule} (the {side_name or 'right'}"
            "-side rule; checked against the file's passive segments where it has any)")
    elif len(table_vals) not in (0, 360):
        warnings.append(warning("read.gravity_table_ignored",
                                f"gravity table has {len(table_vals)} values, not 360: ignored",
                                value=len(table_vals)))
    return gravity_table, candidates


def _frame(angle_frame, md: dict, warnings: list):
    """The angle frame (``angle_frame``, else the CON-TREX knee convention, with a warning
    when the pattern does not name the knee) and whether the pattern names the knee."""
    pattern = (md.get("pattern", "") + " " + md.get("protocol_name", "")).lower()
    names_knee = any(w in pattern for w in ("polv", "knee", "knie"))
    if angle_frame is not None:
        return get_frame(angle_frame), names_knee
    if not names_knee:
        warnings.append(warning("read.frame_assumed",
                                "the pattern does not name the knee: the angle column is "
                                "read in the CON-TREX knee convention (α = angle); use "
                                "`angle_frame`", value="contrex-knee"))
    return get_frame("contrex-knee"), names_knee


def read_ctm(raw: RawInput, text: str, *, columns=None, units=None, angle_frame=None,
             include_personal=False):
    """Read a CON-TREX MJ .CTM file (see the module docstring).

    Raises
    ------
    InputError
        No [data] section, a row cut short or not numeric (line and column
        named), fewer rows than the header's sample count, or no sampling rate.
    """
    name = raw.name
    sections, data_lines = parse_sections(text, name)
    if data_lines is None:
        if str(name).lower().endswith(".cta"):  # the header a practice trial leaves behind
            raise InputError("CON-TREX .CTA file: a practice trial without samples (no [data] "
                             "section); nothing to read", path=name)
        raise InputError("CON-TREX file without a [data] section (truncated?)", path=name)
    if not data_lines:
        raise InputError("CON-TREX file with an empty [data] section", path=name)
    fs = _sampling_rate(sections, name)
    n_said = _get(sections, "measurement", "samples")
    n_said = int(_num(n_said[0])) if n_said and _num(n_said[0]) is not None else None

    arr, lines = _data_array(data_lines, name)
    index = np.arange(len(arr))
    if len(arr) and np.all(arr[-1] == 0):
        arr, index, lines = arr[:-1], index[:-1], lines[:-1]
    if n_said is not None and arr.shape[0] < n_said:
        raise InputError(f"the file looks truncated: [Measurement] says {n_said} samples, "
                         f"[data] holds {arr.shape[0]}", path=name)
    torque, speed, angle = arr[:, 0], arr[:, 1], arr[:, 2]
    warnings: list[str] = []
    invalid = ~valid_positions(angle, name)
    if invalid.any():
        keep = ~invalid
        warnings.append(warning("read.samples_dropped",
                                f"dropped {int(invalid.sum())} samples whose angle "
                                f"({angle[invalid][0]:g}°) is not a valid arm position (before "
                                f"the position was read)", value=int(invalid.sum())))
        torque, speed, angle, index, lines = (x[keep] for x in (torque, speed, angle, index,
                                                                 lines))
    t = index / fs
    check_time(t, name, lines)

    md, side_name, zero, gravity_corrected = _metadata(sections, fs, name)

    extra = _markers(sections, index, md, name)

    frame, names_knee = _frame(angle_frame, md, warnings)
    date, time = _when(sections, md)
    md[SESSION] = identity(test_date=date, test_time=time,
                           protocol=md.get("protocol_name") or md.get("program"),
                           side=side_name, joint="knee" if names_knee else None,
                           speeds_dps=md.get("speeds_dps"))
    gravity_table, candidates = _gravity_table(sections, zero, frame, side_name, md,
                                               warnings)
    pnames = (_get(sections, "measurement", "parameter names") or []) + ["", "", ""]
    pnames = [p or f"column {i + 1}" for i, p in enumerate(pnames[:3])]
    if include_personal:
        md["personal"] = {k: " ".join(v) for _, k, v in sections.get("session", [])}
    ignored = [f"`columns` {r}" for r in (columns or {})] + [f"`units` {r}" for r in (units or {})]
    if ignored:
        warnings.append(warning("read.options_ignored",
                                f"{', '.join(ignored)} not used: a CON-TREX file's columns "
                                "(torque, speed, angle) and units (N·m, °/s, °) are fixed by "
                                "its format"))
    return assemble(
        raw=raw, dialect="contrex-ctm", time_s=t, angle_file_deg=angle,
        torque_file_nm=torque, frame=frame, velocity_file_deg_s=speed,
        columns={"torque": f"{pnames[0]} (column 1)", "velocity": f"{pnames[1]} (column 2)",
                 "angle": f"{pnames[2]} (column 3)", "time": "sample index / samplingrate"},
        units={"time": "s", "angle": "deg", "velocity": "deg/s", "torque": "N·m"},
        extra=extra, metadata=md, warnings=warnings, gravity_corrected=gravity_corrected,
        gravity_table=gravity_table, gravity_table_candidates=candidates,
        file_frame="contrex-knee" if names_knee else None,
    )
