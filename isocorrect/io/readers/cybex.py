"""Cybex/HUMAC CSV exports (verified against real exports of both dialects).

Two dialects, both 100 Hz, comma separated, one header line:

``cybex-5col``
    Five all-quoted columns ``Status, Time(Seconds), Position(Degrees),
    Torque(Newton-Meters), Speed(deg/sec)``.
``cybex-16col``
    Sixteen columns, torque in ``Foot-Pounds``, speed ``Speed(d/s)``, plus
    ``End Pnt 0`` (the half-repetition index: 0, 1, ... one per movement) and
    event columns (``Pos Start``, ``Pos End``, ``Trq Start``, ``Peak Trq Start``...)
    that hold a half-repetition index on the sample where the event happens.

Conventions found in the files and how they are mapped:

- ``Position`` is knee flexion in degrees (≈ 90 seated start, ≈ 0 full
  extension), so the default angle frame is ``knee`` (α = −position). The
  files do not name the joint: the frame is recorded and a warning says it
  was assumed; give ``angle_frame`` for another joint.
- ``Speed`` is signed but its sense relative to the position differs between
  exports (a right-side 5-column sample has speed = +d position/dt, a
  left-side 16-column sample speed = −d position/dt). The reader measures it from
  the data (the sign of Σ speed · d position/dt) and records it in
  ``metadata["speed_sense"]``; velocity is then taken in the position's sense.
- ``Torque`` is unsigned. Its direction is the direction of motion (the sign
  of the velocity, holding the last non-zero sign through stops): true for
  concentric work, which is what these exports hold. For eccentric Cybex work
  this rule gives the wrong sign; for an isometric file (|speed| below
  5 °/s throughout) the direction is unknown and the torque is taken as positive in
  the model frame (knee extension for the ``knee`` frame), with a warning.
- ``Status``: 1 active, 5 deceleration, 9 change of direction, 11/15 end,
  0 finished; kept per sample in ``extra["status"]``. The last row is all
  zeros (status 0) and is dropped.
- The file name carries time of day, speed, repetitions, side and set
  (``Doe 10_38_18 AM 60 4 Right 10.csv``); they go to ``metadata``. Its first
  word may be the subject's initials or name: it is kept only with
  ``include_personal``.
- Speed: the file name's number after the time of day is the programmed
  speed of an isokinetic export (the angle of an isometric one). Where the
  data run at it, it goes to ``metadata["speeds_dps"]`` and, per sample, to
  ``extra["speed_dps"]``. The machine brings the arm back much faster (the
  "fast returns", about 175 °/s in a 60 °/s test): the segmentation takes
  sweeps faster than 1.5 × the programmed speed as returns, with phase
  ``return``, out of the outcomes and ratios; the unsigned torque's sign is
  unknown there (the motion rule above would call them concentric).
- Units: the torque unit comes from the header (``--unit torque=...``
  overrides it: N·m or ft·lbf; anything else is refused naming those).
- Gravity: the export does not say whether the reading was gravity
  corrected (``gravity_corrected`` None).
"""

from __future__ import annotations


import numpy as np

from isocorrect.errors import InputError, ParameterError
from isocorrect.io.frames import get_frame, joint_of_frame
from isocorrect.io.privacy import EXPORT_NAME
from isocorrect.io.readers._common import (
    RawInput, assemble, auxiliary_column, check_row_lengths, check_time, column_values,
    direction_from_speed, split_table, unit_override_warning,
)
from isocorrect.io.identity import SESSION, identity
from isocorrect.io.readers.headers import unit_from_name
from isocorrect.messages import warning
from isocorrect.signal.derivative import derivative
from isocorrect.units import DEG, TO_SI, canonical


def _from_file_name(stem: str, include_personal: bool) -> dict:
    m = EXPORT_NAME.match(stem)
    if not m:
        return {}
    md = {"time_of_day": f"{m['h']}:{m['m']}:{m['s']}{(' ' + m['ampm'].upper()) if m['ampm'] else ''}",
          "name_speed_or_angle": float(m["speed"]), "repetitions_in_name": int(m["reps"]),
          "side": m["side"].lower(), "set_in_name": int(m["set"])}
    if include_personal and m["who"].strip():
        md["personal"] = {"file_name_prefix": m["who"].strip()}
    return md


#: Torque units a Cybex export (or ``--unit torque=...``) may be in: canonical → how it is printed.
TORQUE_UNITS = {"nm": "N·m", "ftlbf": "ft·lbf"}


def _torque_unit_override(units, header_unit: str) -> str:
    """The torque unit to read: ``units["torque"]`` if given, else the header's.

    Raises
    ------
    ParameterError
        An unknown unit, a unit that is not a torque unit, or an override for
        another role (the export fixes time in s, position in degrees and
        speed in deg/s): one line naming what is accepted.
    """
    accepted = ", ".join(f"{v} ({k})" for k, v in TORQUE_UNITS.items())
    out = header_unit
    for role, u in (units or {}).items():
        if role != "torque":
            raise ParameterError(f"`units` {role}={u}: a Cybex export states its {role} unit "
                                 "itself; only the torque unit can be overridden (accepted: "
                                 f"{accepted})", param="units", value=f"{role}={u}")
        try:
            c = canonical(str(u))
        except KeyError:
            c = None
        if c not in TORQUE_UNITS:
            raise ParameterError(f"`units` torque={u}: unknown torque unit for a Cybex "
                                 f"export; accepted: {accepted} (also spelled Nm, N-m, ft-lb, "
                                 "foot-pounds)", param="units", value=f"torque={u}")
        out = c
    return out


def _programmed_speed(md: dict, vel_dps: np.ndarray, dynamic: bool, warnings: list[str]):
    """The programmed speed from the file name, if the data agree (else None).

    The number after the time of day is the speed of an isokinetic export
    (``Doe 10_38_18 AM 60 4 Right 10``: 60 °/s) and the angle of an isometric
    one. It is taken as the speed only when the file moves and at least a
    quarter of its moving samples run within 10 % of it.
    """
    v = md.get("name_speed_or_angle")
    if not dynamic or not v or v <= 0:
        return None
    speed = np.abs(vel_dps)
    moving = speed > 5.0
    if moving.sum() < 10:
        return None
    share = float(np.mean(np.abs(speed[moving] - v) <= 0.1 * v))
    if share < 0.25:
        warnings.append(warning("read.name_speed_not_taken",
                                f"the file name gives {v:g} °/s but only {share:.0%} of the "
                                "moving samples run at that speed: not taken as the programmed "
                                "speed", value=float(v) * DEG))
        return None
    return float(v)


def _end_row(row: list[str], status, roles: tuple[int, ...]) -> bool:
    """The export's closing row: status 0, or (no status) zero position, torque and speed."""
    if status is not None and status.size and status[-1] == 0:
        return True
    if status is not None and status.size and np.isfinite(status[-1]):
        return False
    try:
        return all(float(row[j].strip().strip('"') or "nan") == 0.0 for j in roles)
    except (ValueError, IndexError):
        return False


def _speed_in_position_sense(pos, speed, t, md: dict) -> np.ndarray:
    """The speed column signed as d(position)/dt: its sense relative to the position is
    taken from the data (and said in ``md["speed_sense"]``)."""
    dpos = derivative(pos, t)
    moving = np.abs(speed) > 1.0
    sense = 1.0
    if moving.sum() > 10:
        c = float(np.sum(speed[moving] * dpos[moving]))
        sense = 1.0 if c >= 0 else -1.0
    md["speed_sense"] = "speed = +d(position)/dt" if sense > 0 else "speed = −d(position)/dt"
    return sense * speed  # deg/s in the position's sense


#: Status codes of a movement's or a contraction's closing sample (11, 15: end).
END_STATUS = (11, 15)


def closing_rows_kept(marker: np.ndarray, status: np.ndarray | None) -> np.ndarray:
    """The half-repetition index with each closing sample kept in its own movement.

    The export steps the index on the closing row of a movement or contraction (status
    11 or 15), which is still that movement's last sample (its torque is the
    contraction's, not the next one's): such a row takes the index of the row before.

    Parameters
    ----------
    marker : ndarray of int
        Half-repetition index per sample (−1 blank).
    status : ndarray of int or None
        The Status column per sample.

    Returns
    -------
    ndarray of int
    """
    if status is None or marker.size < 2 or status.shape != marker.shape:
        return marker
    out = marker.copy()
    step = np.flatnonzero((marker[1:] != marker[:-1]) & np.isin(status[1:], END_STATUS)
                          & (marker[:-1] >= 0)) + 1
    out[step] = marker[step - 1]
    return out


def marker_repetitions(marker: np.ndarray) -> int:
    """Repetitions the half-repetition index delimits: the distinct ``index // 2``.

    A dynamic repetition is two movements (indices 2k and 2k + 1); an isometric
    contraction fills a whole repetition in one window, so the index steps by 2
    (0, 2, 4, ...). Both count k = index // 2, the closing row's index included in
    the last window.

    Parameters
    ----------
    marker : ndarray of int
        Half-repetition index per sample, −1 where blank.

    Returns
    -------
    int
    """
    return int(np.unique(marker[marker >= 0] // 2).size)


def _half_repetitions(table, name, used: tuple, md: dict, extra: dict,
                      warnings: list[str]) -> None:
    """The 16-column export's half-repetition index (``extra["half_rep"]``, movement and
    repetition counts in ``md``) and its event columns (sample indices)."""
    hdr = table.header
    low = [h.lower() for h in hdr]
    md["repetitions"] = None
    jh = low.index("end pnt 0") if "end pnt 0" in low else None
    hv = None if jh is None else auxiliary_column(table, jh, name, warnings)
    if hv is not None:
        # the half-repetition index; blank before the first movement (and wherever the
        # export leaves it out): -1, no movement
        marker = closing_rows_kept(np.where(np.isnan(hv), -1, hv).astype(int),
                                   extra.get("status"))
        extra["half_rep"] = marker
        extra["rep_marker"] = marker
        n_moves = int(np.unique(marker[marker >= 0]).size)
        md["movements"] = n_moves
        md["repetitions"] = marker_repetitions(marker)
    if jh is not None:
        events = {}
        for j in range(len(hdr)):
            if j in used or j == jh:
                continue
            ev = auxiliary_column(table, j, name, warnings)
            if ev is not None:
                events[hdr[j]] = [int(i) for i in np.flatnonzero(~np.isnan(ev))]
        md["events_sample_index"] = events


def _column(low: list[str], prefix: str, name, required: bool = True) -> int | None:
    """The first column whose (lower-case) header starts with ``prefix``."""
    for j, h in enumerate(low):
        if h.startswith(prefix):
            return j
    if not required:
        return None
    raise InputError(f"Cybex export without a {prefix!r} column", path=name)


def _frame_and_torque(angle_frame, torque_abs, direction, known: bool,
                      warnings: list[str]):
    """The angle frame (knee unless given) and the unsigned torque signed: by the direction
    of motion when it is known, else positive in the model frame (said in ``warnings``)."""
    if angle_frame is None:
        frame = get_frame("knee")
        warnings.append(warning("read.frame_assumed",
                                "the export does not name the joint: position read as knee "
                                "flexion (angle frame 'knee', α = −position); use "
                                "`angle_frame` for another joint", value="knee"))
    else:
        frame = get_frame(angle_frame)
    # one line per cause: an isometric file has no motion to take a sign from
    if known:
        torque_file = torque_abs * direction
        warnings.append(warning("read.torque_sign_from_motion",
                                "Cybex torque is unsigned: its sign is taken from the direction "
                                "of motion, which is right for concentric work only"))
    else:
        torque_file = torque_abs * frame.sign  # positive in the model frame
        warnings.append(warning("read.torque_sign_assumed",
                                "Cybex torque is unsigned and its direction unknown: the arm "
                                "does not move (isometric); torque taken as positive in the "
                                "model frame (knee extension for 'knee')"))
    return frame, torque_file


def read_cybex(raw: RawInput, text: str, *, dialect: str, columns=None, units=None,
               angle_frame=None, include_personal=False):
    """Read a Cybex/HUMAC CSV export (see the module docstring).

    Raises
    ------
    InputError
        Missing columns, a non-numeric cell (line and column named), a
        truncated row, time out of order.
    """
    name = raw.name
    table = split_table(text, name)
    check_row_lengths(table, name)
    hdr = table.header
    low = [h.lower() for h in hdr]

    jt, jp, jq, jv = (_column(low, p, name) for p in ("time", "position", "torque", "speed"))
    warnings: list[str] = []
    # Status is auxiliary: blank, garbage or missing, the samples are still read
    js = _column(low, "status", name, required=False)
    status = None if js is None else auxiliary_column(table, js, name, warnings)
    if js is None:
        warnings.append(warning("read.no_status_column",
                                "no Status column: the export's end-of-file row is recognised "
                                "by its zero position, torque and speed"))
    # drop the final all-zero row (status 0): it is the end-of-file marker, not a sample
    if table.rows and _end_row(table.rows[-1], status, (jp, jq, jv)):
        keep = np.arange(len(table.rows) - 1)
        table.rows = table.rows[:-1]
        table.line_no = table.line_no[keep]
        status = None if status is None else status[keep]
    if not table.rows:
        raise InputError("a header but no data rows", path=name, line=table.header_line)
    get = {j: column_values(table, j, name, required=True) for j in (jt, jp, jq, jv)}
    t_unit = unit_from_name(hdr[jt])[1] or "s"
    q_written = unit_from_name(hdr[jq])[1]
    q_unit = _torque_unit_override(units, q_written or "nm")
    t = get[jt] * TO_SI[t_unit]
    check_time(t, name, table.line_no, jt + 1)
    pos = get[jp]
    speed = get[jv]
    torque_abs = np.abs(get[jq] * TO_SI[q_unit])
    w_unit = unit_override_warning("torque", hdr[jq], q_written, q_unit)
    if w_unit:
        warnings.append(w_unit)
    md = {"vendor": "Cybex/HUMAC", "dialect_note": "5 quoted columns, N·m" if dialect ==
          "cybex-5col" else "16 columns, ft·lbf, half-repetition index"}
    md.update(_from_file_name(raw.path.stem if raw.path else "", include_personal))

    vel_pos = _speed_in_position_sense(pos, speed, t, md)  # deg/s
    # below 5 deg/s the speed is noise and arm compliance (isometric files reach 1.6 deg/s)
    direction, known = direction_from_speed(np.where(np.abs(vel_pos) > 5.0, vel_pos, 0.0))

    frame, torque_file = _frame_and_torque(angle_frame, torque_abs, direction, known,
                                           warnings)

    extra = {}
    if status is not None:
        # blank status cells (there are none in the real exports) read as -1: unknown
        extra["status"] = np.where(np.isnan(status), -1, status).astype(int)
    prog = _programmed_speed(md, vel_pos, known, warnings)
    if prog is not None:
        # the programmed speed, per sample as in simulated files: a sweep much faster than it
        # is the machine's return (its torque sign unknown: see the segmentation)
        md["speeds_dps"] = [prog]
        extra["speed_dps"] = np.full(t.size, prog)
    md[SESSION] = identity(test_time=md.get("time_of_day"), side=md.get("side"),
                           joint=joint_of_frame(frame),
                           speeds_dps=md.get("speeds_dps"), set=md.get("set_in_name"))
    _half_repetitions(table, name, (js, jt, jp, jq, jv), md, extra, warnings)
    return assemble(
        raw=raw, dialect=dialect, time_s=t, angle_file_deg=pos, torque_file_nm=torque_file,
        frame=frame, velocity_file_deg_s=vel_pos,
        columns={**({"status": hdr[js]} if js is not None else {}), "time": hdr[jt],
                 "angle": hdr[jp], "torque": hdr[jq], "velocity": hdr[jv]},
        units={"time": "s", "angle": "deg", "velocity": "deg/s",
               "torque": "ft·lbf" if q_unit == "ftlbf" else "N·m"},
        extra=extra, metadata=md, warnings=warnings, gravity_corrected=None,
    )
