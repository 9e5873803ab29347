"""C3D files from motion-capture labs: dynamometer analog channels, and the limb from markers.

A lab records the dynamometer's analog outputs (angle, velocity, torque) through its
motion-capture system. The file stores volts: which channel is which, and the lab's
scale factors (unit per volt) and offsets, come from a channel map
(:class:`C3DMap`: a small TOML, see docs/c3d.md). Where the file has markers, the limb
angle β is the angle of the segment from a proximal to a distal marker in the
sagittal plane, in the model frame (0 along the ``forward`` axis, 90° along ``up``),
interpolated onto the analog samples. Reading needs the optional ``ezc3d`` package
(extra ``c3d``).

Without a map, channels are found by their labels (``Angle``, ``Angular Velocity``,
``Torque``), and a channel whose unit is volts is refused: the scale is the lab's.
"""

from __future__ import annotations

import os
import re
import tempfile
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from isocorrect.errors import InputError, ParameterError
from isocorrect.io.frames import get_frame, joint_of_frame
from isocorrect.io.identity import SESSION, identity
from isocorrect.io.readers._common import RawInput, assemble
from isocorrect.messages import warning
from isocorrect.units import DEG, to_si

#: The magic of a C3D file: byte 1 is 0x50 (the header's key); byte 0 points at the
#: parameter block (detection: :mod:`isocorrect.io.readers.detect`).
C3D_MAGIC_BYTE = 0x50
#: Labels tried for each role when the map does not name a channel.
DEFAULT_LABELS = {"angle": ("angle", "position"), "velocity": ("angular velocity", "velocity"),
                  "torque": ("torque", "moment")}
#: The unit each role is converted to (the unit its scaled values are in, by default).
DEFAULT_UNITS = {"angle": "deg", "velocity": "deg/s", "torque": "N·m"}
_AXES = {"x": 0, "y": 1, "z": 2}
#: Map files looked for beside a C3D file, in this order (``NAME`` is the file's stem).
MAP_NAMES = ("{stem}.c3d.toml", "c3d-map.toml")


@dataclass
class Channel:
    """One analog channel's role: its label, and value = scale · (volts − offset_v)."""

    label: str | None = None
    scale: float | None = None
    offset_v: float = 0.0
    unit: str | None = None


@dataclass
class C3DMap:
    """Which analog channel is which, their scales, and the limb markers.

    Attributes
    ----------
    channels : dict
        Role (``angle``, ``velocity``, ``torque``) → :class:`Channel`.
    angle_frame : str or None
        The frame of the scaled angle (a preset such as ``ankle``, or ``"sign,zero"``).
    proximal, distal : str or None
        Marker labels of the limb segment (β from proximal to distal).
    forward, up : str
        Lab axes (``+x``, ``-y``...) of the model frame's 0° and 90° directions.
    source : str
        Where the map came from (for messages and provenance).
    """

    channels: dict[str, Channel] = field(default_factory=dict)
    angle_frame: str | None = None
    proximal: str | None = None
    distal: str | None = None
    forward: str = "+x"
    up: str = "+z"
    source: str = "defaults"


def _channel(role: str, spec: Any, where: str) -> Channel:
    if isinstance(spec, str):
        return Channel(label=spec)
    if not isinstance(spec, Mapping):
        raise ParameterError(f"{where}: channels.{role} must be a label or a table",
                             param=f"channels.{role}")
    unknown = set(spec) - {"label", "scale", "offset_v", "unit"}
    if unknown:
        raise ParameterError(f"{where}: channels.{role}: unknown key {sorted(unknown)[0]!r}",
                             param=f"channels.{role}")
    try:
        scale = None if spec.get("scale") is None else float(spec["scale"])
        offset = float(spec.get("offset_v", 0.0))
    except (TypeError, ValueError):
        raise ParameterError(f"{where}: channels.{role}: scale and offset_v must be numbers",
                             param=f"channels.{role}") from None
    return Channel(label=spec.get("label"), scale=scale, offset_v=offset, unit=spec.get("unit"))


def c3d_map_from_dict(d: Mapping[str, Any], source: str = "options") -> C3DMap:
    """A :class:`C3DMap` from a dict (a TOML file's content, or options).

    Raises
    ------
    ParameterError
        Unknown role or key, a scale that is not a number, a bad axis.
    """
    unknown = set(d) - {"channels", "angle_frame", "markers"}
    if unknown:
        raise ParameterError(f"{source}: unknown key {sorted(unknown)[0]!r}")
    chans = {}
    for role, spec in (d.get("channels") or {}).items():
        if role not in DEFAULT_UNITS:
            raise ParameterError(f"{source}: unknown channel role {role!r} (angle, velocity, "
                                 "torque)", param="channels")
        chans[role] = _channel(role, spec, source)
    mk = d.get("markers") or {}
    m = C3DMap(channels=chans, angle_frame=d.get("angle_frame"), proximal=mk.get("proximal"),
               distal=mk.get("distal"), forward=mk.get("forward", "+x"), up=mk.get("up", "+z"),
               source=source)
    for ax in (m.forward, m.up):
        _axis(ax, source)
    if (m.proximal is None) != (m.distal is None):
        raise ParameterError(f"{source}: markers needs both proximal and distal", param="markers")
    return m


def load_c3d_map(path) -> C3DMap:
    """Read a channel map from a TOML file (docs/c3d.md).

    Raises
    ------
    InputError
        The file is missing or not TOML.
    ParameterError
        Its content is not a map.
    """
    p = Path(path)
    try:
        d = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("channel map not found", path=p) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"channel map is not TOML: {exc}", path=p) from None
    except RecursionError:
        raise InputError("channel map is not TOML that can be read: nested too deeply",
                         path=p) from None
    return c3d_map_from_dict(d, source=str(p))


def map_path(path: Path | None) -> Path | None:
    """Where the map beside a C3D file is (``NAME.c3d.toml``, else ``c3d-map.toml``).

    Parameters
    ----------
    path : Path or None
        The C3D file.

    Returns
    -------
    Path or None
        The first of :data:`MAP_NAMES` that is a file; None when there is none.
    """
    if path is None:
        return None
    for pattern in MAP_NAMES:
        cand = Path(path).with_name(pattern.format(stem=Path(path).stem))
        if cand.is_file():
            return cand
    return None


def find_map(path: Path | None) -> C3DMap | None:
    """The map beside a C3D file (``NAME.c3d.toml``, else ``c3d-map.toml``), if any."""
    where = map_path(path)
    return None if where is None else load_c3d_map(where)


def as_c3d_map(spec) -> C3DMap | None:
    """A :class:`C3DMap` from a map, a dict, a TOML path, or None (None stays None)."""
    if spec is None or isinstance(spec, C3DMap):
        return spec
    if isinstance(spec, Mapping):
        return c3d_map_from_dict(spec)
    return load_c3d_map(spec)


def _axis(spec: str, where: str) -> tuple[int, float]:
    m = re.fullmatch(r"\s*([+-]?)\s*([xyzXYZ])\s*", str(spec))
    if not m:
        raise ParameterError(f"{where}: axis {spec!r}: use +x, -y, z...", param="markers")
    return _AXES[m[2].lower()], -1.0 if m[1] == "-" else 1.0


def _ezc3d():
    try:
        import ezc3d
    except ImportError:
        raise InputError("reading C3D files needs the ezc3d package: pip install "
                         "'isocorrect[c3d]' (or pip install ezc3d)") from None
    return ezc3d


def _open(raw: RawInput):
    """ezc3d's reading of the file (bytes or stdin through a temporary file)."""
    ezc3d = _ezc3d()
    if raw.path is not None:
        try:
            return ezc3d.c3d(str(raw.path), extract_forceplat_data=False)
        except Exception as exc:  # ezc3d raises plain RuntimeErrors on a damaged file
            raise InputError(f"not a readable C3D file: {exc}", path=raw.name) from None
    fd, tmp = tempfile.mkstemp(suffix=".c3d")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw.data)
        return ezc3d.c3d(tmp)
    except Exception as exc:
        raise InputError(f"not a readable C3D file: {exc}", path=raw.name) from None
    finally:
        os.unlink(tmp)


def _param(c3d, group: str, name: str, default=None):
    try:
        return c3d["parameters"][group][name]["value"]
    except KeyError:
        return default


def _find_label(labels: list[str], role: str, given: str | None, name: str) -> int | None:
    low = [lab.strip().lower() for lab in labels]
    if given is not None:
        if given.strip().lower() not in low:
            raise InputError(f"no analog channel {given!r} for the {role} (channels: "
                             f"{', '.join(labels)})", path=name)
        return low.index(given.strip().lower())
    for stem in DEFAULT_LABELS[role]:  # 'Angle.1' for 'angle', not 'Angular Velocity.1'
        hits = [i for i, lab in enumerate(low) if re.match(rf"{re.escape(stem)}(\W|$)", lab)]
        if hits:
            return hits[0]
    return None


def _scaled(volts: np.ndarray, ch: Channel, file_unit: str, role: str, name: str):
    """A channel in its role's unit: scale · (v − offset), then to degrees or N·m."""
    unit = ch.unit or DEFAULT_UNITS[role]
    if ch.scale is None:
        if file_unit.strip().lower() in ("v", "mv", "volt", "volts", ""):
            raise InputError(f"the {role} channel holds volts: give its scale ({unit} per "
                             "volt) in a channel map (docs/c3d.md)", path=name)
        unit, scale = file_unit, 1.0
    else:
        scale = ch.scale
    values = scale * (volts - ch.offset_v)
    try:
        si = to_si(values, unit)
    except KeyError:
        raise ParameterError(f"unknown unit {unit!r} for the {role}", path=name) from None
    return si / DEG if role in ("angle", "velocity") else si, unit


def _marker_beta(c3d, cmap: C3DMap, t_analog: np.ndarray, name: str, warnings: list[str]):
    """β (rad, model frame) on the analog time base from the two limb markers, or None."""
    if cmap.proximal is None:
        return None
    labels = list(_param(c3d, "POINT", "LABELS", []) or [])
    low = [lab.strip().lower() for lab in labels]
    idx = []
    for m in (cmap.proximal, cmap.distal):
        if m.strip().lower() not in low:
            raise InputError(f"no marker {m!r} (markers: {', '.join(labels) or 'none'})",
                             path=name)
        idx.append(low.index(m.strip().lower()))
    pts = np.asarray(c3d["data"]["points"], dtype=float)[:3]
    v = pts[:, idx[1], :] - pts[:, idx[0], :]
    (fa, fs), (ua, us) = _axis(cmap.forward, name), _axis(cmap.up, name)
    beta = np.arctan2(us * v[ua], fs * v[fa])
    rate = float(np.ravel(_param(c3d, "POINT", "RATE", [0.0]))[0])
    first = c3d["header"]["points"]["first_frame"]
    t_pts = (first + np.arange(beta.size)) / rate
    ok = np.isfinite(beta)
    beta[ok] = np.unwrap(beta[ok])  # across the gaps too (a NaN would spread through unwrap)
    if ok.sum() < 2:
        raise InputError(f"markers {cmap.proximal!r}/{cmap.distal!r} are missing in every frame",
                         path=name)
    if (~ok).sum():
        warnings.append(warning("read.markers_missing",
                                f"limb markers missing in {(~ok).sum()} of {ok.size} frames: β "
                                "interpolated over the gaps", value=int((~ok).sum())))
    return np.interp(t_analog, t_pts[ok], beta[ok])


def read_c3d(raw: RawInput, *, c3d_map: C3DMap | None = None, columns=None, units=None,
             angle_frame=None, include_personal=False):
    """Read a C3D file's dynamometer channels (and limb markers) into a Session.

    Parameters
    ----------
    raw : RawInput
    c3d_map : C3DMap, optional
        Default: the map beside the file (:func:`find_map`), else labels only.
    columns : dict, optional
        Role → analog label, overriding the map's.
    units : dict, optional
        Role → unit of the scaled values, overriding the map's.
    angle_frame : str, optional
        Overrides the map's frame.
    include_personal : bool
        Unused: C3D subject fields are never kept.

    Returns
    -------
    Session
        The mapped analog channels in SI and the model frame (β from the markers if mapped).

    Raises
    ------
    InputError
        Unreadable file, a missing channel or marker, volts without a scale.
    """
    name = raw.name
    cmap = c3d_map or find_map(raw.path) or C3DMap()
    c3d = _open(raw)
    labels = [str(x) for x in (_param(c3d, "ANALOG", "LABELS", []) or [])]
    file_units = [str(x) for x in (_param(c3d, "ANALOG", "UNITS", []) or [])]
    file_units += [""] * (len(labels) - len(file_units))
    analogs = np.asarray(c3d["data"]["analogs"], dtype=float).reshape(len(labels), -1)
    rate = float(np.ravel(_param(c3d, "ANALOG", "RATE", [0.0]))[0])
    if not labels or analogs.shape[1] < 2 or not rate > 0:
        raise InputError("C3D file without analog samples", path=name)
    first = c3d["header"]["points"]["first_frame"] / float(np.ravel(
        _param(c3d, "POINT", "RATE", [rate]))[0] or rate)
    t = first + np.arange(analogs.shape[1]) / rate
    vals, used, found_units, warnings = {}, {}, {}, []
    for role in ("angle", "velocity", "torque"):
        ch = cmap.channels.get(role, Channel())
        ch = Channel((columns or {}).get(role, ch.label), ch.scale, ch.offset_v,
                     (units or {}).get(role, ch.unit))
        i = _find_label(labels, role, ch.label, name)
        if i is None:
            if role == "velocity":
                continue
            raise InputError(f"no analog channel for the {role}: name it in a channel map "
                             f"(channels: {', '.join(labels)})", path=name)
        vals[role], found_units[role] = _scaled(analogs[i], ch, file_units[i], role, name)
        used[role] = labels[i]
    frame_spec = angle_frame or cmap.angle_frame
    if frame_spec is None:
        warnings.append(warning("read.frame_assumed",
                                "C3D: no angle frame in the channel map: the angle read in the "
                                "model frame (give angle_frame, docs/c3d.md)", value="model"))
    frame = get_frame(frame_spec or "model")
    md = {"vendor": "C3D (motion capture)", "analog_rate_hz": rate, "channel_map": cmap.source,
          "channels": used, "software": " ".join(str(x) for x in (_param(
              c3d, "MANUFACTURER", "SOFTWARE", []) or []))}
    md[SESSION] = identity(
        test_date=_first(_param(c3d, "TRIAL", "DATE", [])), test_time=_first(_param(
            c3d, "TRIAL", "TIME", [])), joint=joint_of_frame(frame_spec))
    session = assemble(raw=raw, dialect="c3d", time_s=t, angle_file_deg=vals["angle"],
                       torque_file_nm=vals["torque"], frame=frame,
                       velocity_file_deg_s=vals.get("velocity"), columns=used,
                       units=found_units, metadata=md, warnings=warnings,
                       file_frame=cmap.angle_frame)
    beta = _marker_beta(c3d, cmap, t, name, session.warnings)
    if beta is not None:
        session.limb_angle_rad = beta
        session.columns["limb_angle"] = f"markers {cmap.proximal} → {cmap.distal}"
    return session


def _first(values) -> Any:
    """The first value of a C3D parameter (None when it has none)."""
    flat = list(np.ravel(values)) if values is not None else []
    return str(flat[0]) if flat else None


__all__ = ["C3DMap", "Channel", "read_c3d", "load_c3d_map", "c3d_map_from_dict", "find_map",
           "map_path", "as_c3d_map", "C3D_MAGIC_BYTE"]
