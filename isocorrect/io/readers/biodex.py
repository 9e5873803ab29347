"""Biodex System 3/4 text exports — NOT VERIFIED against a real export.

No real Biodex file was available; this layout comes from descriptions of
other people's parsers (docs/formats.md): a header of ``key: value`` lines (which
may hold the patient's name, ID and birth date: none of it is kept), then a
line ``Set Rep mSec TORQUE POSITION POS_ANAT VELOCITY`` and space-separated
numbers.

Assumptions (each stated in ``Session.warnings``):

- time ``mSec`` in ms; ``POS_ANAT`` (anatomical degrees) is the angle;
  ``VELOCITY`` in °/s; ``TORQUE`` in N·m unless the header mentions ft-lb.
- ``TORQUE`` and ``VELOCITY`` are signed in the same sense. The velocity's
  sense relative to ``POS_ANAT`` is measured from the data (the sign of
  Σ velocity · d POS_ANAT/dt) and torque follows it.
- The joint is taken from the header (``knee`` → the ``knee`` frame, angle =
  flexion); otherwise the ``model`` frame is used, with a warning.
- ``Set`` and ``Rep`` are kept per sample (``extra["set"]``, ``extra["rep"]``,
  ``extra["rep_marker"]``).
"""

from __future__ import annotations

import re

import numpy as np

from isocorrect.errors import InputError
from isocorrect.io.frames import get_frame
from isocorrect.signal.derivative import derivative
from isocorrect.io.readers._common import (
    RawInput, assemble, check_row_lengths, check_time, column_values, split_table,
)
from isocorrect.messages import warning
from isocorrect.units import FT_LBF_TO_NM, to_si

NOT_VERIFIED = warning(
    "read.not_verified",
    "Biodex reader: not verified against a real export (layout from documentation)",
    value="biodex")

_HDR = re.compile(r"^\s*set\s+rep\s+msec\s+torque\s+position\s+pos_anat\s+velocity\b", re.I)


def read_biodex(raw: RawInput, text: str, *, columns=None, units=None, angle_frame=None,
                include_personal=False):
    """Read a Biodex text export (see the module docstring; not verified)."""
    name = raw.name
    lines = text.splitlines()
    k = next((i for i, ln in enumerate(lines) if _HDR.match(ln)), None)
    if k is None:
        raise InputError("Biodex export without the 'Set Rep mSec TORQUE ...' line", path=name)
    head = "\n".join(lines[:k]).lower()
    table = split_table("\n".join(lines[k:]), name, first_line=k + 1)
    check_row_lengths(table, name)
    low = [h.lower() for h in table.header]
    col = {h: low.index(h) for h in ("set", "rep", "msec", "torque", "pos_anat", "velocity")}
    v = {h: column_values(table, j, name, required=True) for h, j in col.items()}
    t = v["msec"] * 1e-3
    check_time(t, name, table.line_no, col["msec"] + 1)
    warnings = [NOT_VERIFIED]
    ft = bool(re.search(r"ft[- .]?lb|foot[- ]?pound", head))
    tq = v["torque"] * (FT_LBF_TO_NM if ft else 1.0)
    if units and "torque" in units:
        tq = to_si(v["torque"], units["torque"])
    elif not ft:
        warnings.append(warning("read.unit_assumed",
                                "Biodex: torque unit not stated in the header; taken as N·m",
                                value="N·m"))
    pos, vel = v["pos_anat"], v["velocity"]
    dpos = derivative(pos, t)
    moving = np.abs(vel) > 1.0
    sense = -1.0 if moving.sum() > 10 and float(np.sum(vel[moving] * dpos[moving])) < 0 else 1.0
    if angle_frame is None:
        if "knee" in head:
            frame = get_frame("knee")
        else:
            frame = get_frame("model")
            warnings.append(warning("read.frame_assumed",
                                    "Biodex: the joint is not named in the header; POS_ANAT "
                                    "read in the model frame (use `angle_frame`)",
                                    value="model"))
    else:
        frame = get_frame(angle_frame)
    md = {"vendor": "Biodex", "verified": False,
          "speed_sense": "velocity = +d(POS_ANAT)/dt" if sense > 0 else
          "velocity = −d(POS_ANAT)/dt"}
    reps = np.unique(np.stack([v["set"], v["rep"]], axis=1), axis=0)
    md["repetitions"] = int(reps.shape[0])
    rep_marker = np.unique(np.stack([v["set"], v["rep"]], axis=1), axis=0, return_inverse=True)[1]
    return assemble(
        raw=raw, dialect="biodex", time_s=t, angle_file_deg=pos, torque_file_nm=sense * tq,
        frame=frame, velocity_file_deg_s=sense * vel,
        columns={"time": table.header[col["msec"]], "angle": table.header[col["pos_anat"]],
                 "torque": table.header[col["torque"]],
                 "velocity": table.header[col["velocity"]]},
        units={"time": "ms", "angle": "deg", "velocity": "deg/s",
               "torque": "ft·lbf" if ft else "N·m"},
        extra={"set": v["set"].astype(int), "rep": v["rep"].astype(int),
               "rep_marker": rep_marker.ravel().astype(int)},
        metadata=md, warnings=warnings, file_frame="knee" if "knee" in head else None,
    )
