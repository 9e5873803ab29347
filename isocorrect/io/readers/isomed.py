"""IsoMed 2000 text exports — NOT VERIFIED against a real export.

No real IsoMed file was available; the layout comes from descriptions of
other people's parsers (docs/formats.md): ten whitespace-separated numeric columns,
with position in 0.1°, torque in 0.1 N·m, velocity in 0.1 °/s and a phase
column. Which column is which is not documented anywhere we could check; the
reader assumes this order (1-based) and lets ``columns`` override any of it
by column number (``columns={"angle": "3"}``):

====  =========================  ===========
col   content                    unit
====  =========================  ===========
1     time                       ms
2     position                   0.1 °
3     torque                     0.1 N·m
4     velocity                   0.1 °/s
5     phase                      code
6–10  other channels (kept)      —
====  =========================  ===========

Lines before the numbers (a header, possibly with the patient's name) are
skipped and never kept. Torque and velocity are taken as signed in the
position's sense; the frame is ``model`` unless ``angle_frame`` is given.
``Session.warnings`` always carries the "not verified" note.
"""

from __future__ import annotations

import re

import numpy as np

from isocorrect.errors import InputError, ParameterError
from isocorrect.io.frames import get_frame
from isocorrect.io.readers._common import RawInput, assemble, cell_shape, check_finite, check_time
from isocorrect.messages import warning

NOT_VERIFIED = warning(
    "read.not_verified",
    "IsoMed reader: not verified against a real export (layout from documentation)",
    value="isomed")

LAYOUT = {"time": 1, "angle": 2, "torque": 3, "velocity": 4, "phase": 5}

_NUM_LINE = re.compile(r"^\s*[+-]?\d")


def read_isomed(raw: RawInput, text: str, *, columns=None, units=None, angle_frame=None,
                include_personal=False, fs_hz=None):
    """Read an IsoMed 2000 export (see the module docstring; not verified)."""
    import pandas as pd

    name = raw.name
    layout = dict(LAYOUT)
    for role, c in (columns or {}).items():
        if role not in layout:
            raise ParameterError(f"`columns` {role}=...: IsoMed roles are {', '.join(layout)}",
                                 param="columns", value=role)
        if not str(c).isdigit() or not 1 <= int(c) <= 10:
            raise ParameterError(f"`columns` {role}={c}: IsoMed columns are numbers 1-10",
                                 param="columns", value=f"{role}={c}")
        layout[role] = int(c)
    lines = text.splitlines()
    data = [(i + 1, ln) for i, ln in enumerate(lines) if ln.strip()]
    first = next((k for k, (_, ln) in enumerate(data) if _NUM_LINE.match(ln)), None)
    if first is None:
        raise InputError("IsoMed export without numeric rows", path=name)
    data = data[first:]
    rows = [ln.replace(",", ".").split() for _, ln in data]
    line_no = np.array([i for i, _ in data])
    lens = np.fromiter((len(r) for r in rows), int, len(rows))
    bad = np.flatnonzero(lens != 10)
    if bad.size:
        i = int(bad[0])
        raise InputError(f"IsoMed rows have 10 columns; this one has {lens[i]}"
                         f"{' (truncated?)' if i == len(rows) - 1 else ''}",
                         path=name, line=int(line_no[i]))
    df = pd.DataFrame(rows)
    vals = {}
    for j in range(10):
        v = pd.to_numeric(df[j], errors="coerce").to_numpy(dtype=float)
        if np.isnan(v).any():
            i = int(np.flatnonzero(np.isnan(v))[0])
            raise InputError(f"not a number ({cell_shape(df[j].iloc[i])})", path=name,
                             line=int(line_no[i]), column=j + 1)
        check_finite(v, f"column {j + 1}", name, line_no, j + 1)
        vals[j + 1] = v
    t = vals[layout["time"]] * 1e-3
    check_time(t, name, line_no, layout["time"])
    frame = get_frame(angle_frame, default="model")
    extra = {"phase": vals[layout["phase"]].astype(int)}
    used = set(layout.values())
    for j in range(1, 11):
        if j not in used:
            extra[f"column_{j}"] = vals[j]
    ph = extra["phase"]
    md = {"vendor": "IsoMed 2000", "verified": False, "layout": layout,
          "phase_changes": int(np.count_nonzero(np.diff(ph)))}
    return assemble(
        raw=raw, dialect="isomed", time_s=t, angle_file_deg=vals[layout["angle"]] * 0.1,
        torque_file_nm=vals[layout["torque"]] * 0.1, frame=frame,
        velocity_file_deg_s=vals[layout["velocity"]] * 0.1,
        columns={r: f"column {c}" for r, c in layout.items()},
        units={"time": "ms", "angle": "0.1 deg", "velocity": "0.1 deg/s", "torque": "0.1 N·m"},
        extra=extra, metadata=md, warnings=[NOT_VERIFIED],
    )
