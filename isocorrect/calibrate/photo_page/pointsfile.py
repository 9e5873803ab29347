"""The points file: the clicked points of each photo, in TOML or CSV.

``isocorrect estimate-offset --method points FILE`` reads it; the page written
by ``isocorrect calibrate-photo`` saves it. The format is documented in
``docs/photo-calibration.md``: top-level defaults (``side``, ``unit``,
``precision``, ``image_width``...) and one ``[[photo]]`` table per photo in
TOML, or one row per photo in CSV.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

from isocorrect.calibrate.points import CONDITIONS, JOINTS, SIDES, UNITS_M, PhotoPoints, \
    default_precision_px
from isocorrect.errors import InputError
from isocorrect.io.inputs import parse_document

#: Keys a photo may carry (TOML tables or CSV columns); the top level gives defaults.
PHOTO_KEYS = ("name", "condition", "axis", "pad", "joint_centre", "level", "alpha_deg",
              "alpha_sd_deg", "time_s", "side", "joint", "precision", "unit", "image_width",
              "image_height", "export", "angle_frame")
DEFAULT_KEYS = ("side", "joint", "unit", "precision", "image_width", "image_height", "export",
                "angle_frame", "condition", "alpha_sd_deg")
CSV_POINTS = {"axis": ("axis_x", "axis_y"), "pad": ("pad_x", "pad_y"),
              "joint_centre": ("joint_x", "joint_y")}
CSV_LEVEL = ("level1_x", "level1_y", "level2_x", "level2_y")


def read_points_file(path: str | Path) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Read a points file (``.toml`` or ``.csv``).

    Parameters
    ----------
    path : path

    Returns
    -------
    photos : list of dict
        One per photo, defaults filled in: ``name``, ``condition``, ``axis``, ``pad``,
        ``joint_centre`` (x, y), ``level`` or None, ``alpha_deg``/``time_s`` or None,
        ``side``, ``joint``, ``unit``, ``precision``, ``export`` (a path relative to the
        file, or None), ``line`` (CSV line, or None).
    top : dict
        The file's top-level keys (``arm_length_cm`` among them, when given).

    Raises
    ------
    InputError
        Missing, unreadable or malformed file; one line naming the file (and the line).
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except FileNotFoundError:
        raise InputError("points file not found", path=path) from None
    except OSError as exc:
        raise InputError(f"cannot read points file: {exc.strerror}", path=path) from None
    except UnicodeDecodeError:
        raise InputError("points file is not UTF-8 text", path=path) from None
    if path.suffix.lower() == ".csv":
        top, raw = {}, _csv_rows(text, path)
    else:
        doc = parse_document(text, "toml", path)
        raw = doc.pop("photo", None)
        if not isinstance(raw, list) or not raw or not all(isinstance(r, dict) for r in raw):
            raise InputError("no [[photo]] tables (each photo: axis, pad, joint_centre)",
                             path=path)
        top = doc
        raw = [(r, None) for r in raw]
    photos = [_photo(r, top, path, k, line) for k, (r, line) in enumerate(raw)]
    return photos, top


def _csv_rows(text: str, path: Path) -> list[tuple[dict[str, Any], int]]:
    lines = [(n, ln) for n, ln in enumerate(text.splitlines(), 1)
             if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError("empty points file", path=path)
    reader = csv.reader(io.StringIO("\n".join(ln for _, ln in lines)))
    rows = list(reader)
    head = [h.strip().lower() for h in rows[0]]
    missing = [c for cols in CSV_POINTS.values() for c in cols if c not in head]
    if missing:
        raise InputError(f"missing column(s) {', '.join(missing)}", path=path, line=lines[0][0])
    out = []
    for (n, _), row in zip(lines[1:], rows[1:]):
        cell = {h: v.strip() for h, v in zip(head, row) if v.strip() != ""}
        rec: dict[str, Any] = {k: v for k, v in cell.items() if k in PHOTO_KEYS}
        try:
            for key, (cx, cy) in CSV_POINTS.items():
                rec[key] = [_float(cell.get(cx), cx), _float(cell.get(cy), cy)]
            if any(c in cell for c in CSV_LEVEL):
                xs = [_float(cell.get(c), c) for c in CSV_LEVEL]
                rec["level"] = [xs[0:2], xs[2:4]]
            for key in ("alpha_deg", "alpha_sd_deg", "time_s", "precision", "image_width",
                        "image_height"):
                if key in rec:
                    rec[key] = _float(rec[key], key)
        except ValueError as exc:
            raise InputError(str(exc), path=path, line=n) from None
        out.append((rec, n))
    if not out:
        raise InputError("no photo rows", path=path)
    return out


def _float(value: Any, key: str) -> float:
    if value is None:
        raise ValueError(f"missing {key}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{key} = {value!r} is not a number") from None
    if not math.isfinite(x):
        raise ValueError(f"{key} = {value!r} is not finite")
    return x


def _point(value: Any, key: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ValueError(f"{key} must be [x, y]")
    return _float(value[0], key), _float(value[1], key)


def _photo(rec: dict, top: dict, path: Path, k: int, line: int | None) -> dict[str, Any]:
    name = str(rec.get("name", f"photo {k + 1}"))
    where = f"photo {k + 1} ({name}): " if line is None else ""

    def get(key, default=None):
        return rec.get(key, top.get(key, default))

    try:
        out: dict[str, Any] = {"name": name, "line": line}
        for key in CSV_POINTS:
            if key not in rec:
                raise ValueError(f"missing {key} = [x, y]")
            out[key] = _point(rec[key], key)
        lv = rec.get("level")
        if lv is not None:
            if not isinstance(lv, (list, tuple)) or len(lv) != 2:
                raise ValueError("level must be [[x1, y1], [x2, y2]]")
            out["level"] = (_point(lv[0], "level"), _point(lv[1], "level"))
        else:
            out["level"] = None
        for key in ("alpha_deg", "time_s"):
            out[key] = None if get(key) is None else _float(get(key), key)
        out["alpha_sd_deg"] = _float(get("alpha_sd_deg", 0.0), "alpha_sd_deg")
        for key, allowed, default in (("side", SIDES, "right"), ("condition", CONDITIONS, "rest"),
                                      ("unit", tuple(UNITS_M), "px"), ("joint", JOINTS, "knee")):
            value = str(get(key, default)).strip().lower()
            if value not in allowed:
                raise ValueError(f"{key} = {value!r}: expected one of {', '.join(allowed)}")
            out[key] = value
        out["precision"] = _precision(get, out["unit"])
        exp = get("export")
        out["export"] = None if exp is None else str(exp)
        out["angle_frame"] = get("angle_frame")
    except ValueError as exc:
        raise InputError(f"{where}{exc}", path=path, line=line) from None
    return out


def _precision(get, unit: str) -> float:
    p = get("precision")
    if p is not None:
        p = _float(p, "precision")
        if p <= 0:
            raise ValueError(f"precision = {p:g} must be positive")
        return p
    w, h = get("image_width"), get("image_height")
    if unit == "px" and w is not None and h is not None:
        return default_precision_px(_float(w, "image_width"), _float(h, "image_height"))
    if unit == "px":
        raise ValueError("no precision: give precision (px, 1 SD of a click) or image_width "
                         "and image_height (the default is 2 px per 1000 px of image)")
    raise ValueError(f"no precision: give precision ({unit}, 1 SD of each coordinate)")


def photo_points(spec: dict[str, Any], *, alpha_deg: float | None = None,
                 alpha_source: str = "given", export_side: str | None = None) -> PhotoPoints:
    """A :class:`~isocorrect.calibrate.points.PhotoPoints` from one :func:`read_points_file` photo.

    Parameters
    ----------
    spec : dict
    alpha_deg : float, optional
        α from an export at ``time_s`` (overrides the file's ``alpha_deg``).
    alpha_source : str
        ``given`` or ``export``.
    export_side : str, optional
        The side the export states.

    Raises
    ------
    ParameterError
        Degenerate values (one line naming the photo).
    """
    a = spec["alpha_deg"] if alpha_deg is None else alpha_deg
    return PhotoPoints(name=spec["name"], axis=spec["axis"], pad=spec["pad"],
                       joint=spec["joint_centre"], precision=spec["precision"],
                       level=spec["level"], alpha_deg=a, alpha_sd_deg=spec["alpha_sd_deg"],
                       alpha_source=alpha_source if a is not None else "image",
                       side=spec["side"], condition=spec["condition"], unit=spec["unit"],
                       joint_name=spec["joint"], export_side=export_side)
