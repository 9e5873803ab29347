"""The calibration file: a versioned record of an offset calibration.

``isocorrect estimate-offset`` writes it; ``isocorrect apply --calibration``
reads it through :func:`load_calibration`. TOML (``.toml``) or JSON
(``.json``); both hold the same keys. The full schema is documented in
``docs/calibration-file.md``. Version 1, top level::

    schema_version = 1
    kind = "isocorrect-calibration"
    method = "reference"            # reference | limb-angle | gravity | manual
    E = 0.0801                      # relative offset d / l_e
    phi_deg = 109.6                 # direction of the joint centre, model frame, deg
    arm_length_m = 0.4              # axis-to-pad distance used
    d_cm = 3.204                    # E · l_e, cm (informative; E and l_e rule)
    cov = [[...], [...]]            # 2×2 covariance of (E, phi_deg)
    angle_frame = "model"           # the angle frame the runs were read in
    identifiable = true
    warnings = []
    [frame]       name, sign, zero_deg of that angle frame
    [interval]    level, method, E = [lo, hi], phi_deg = [lo, hi], d_cm = [lo, hi]
    [fit]         residual_rms_nm, noise_floor_nm, n_samples, n_eff, loss, ...
    [gravity]     mgl_nm, mgl_interval_nm (gravity method only)
    [anatomy]     anterior_cm, superior_cm (knee reading of φ, see the docs)
    [provenance]  tool, version, created_utc, command, [provenance.inputs] name = sha256

Only ``schema_version``, ``E``, ``phi_deg`` and ``arm_length_m`` are required,
so that a calibration measured elsewhere can be written by hand; a missing
``cov`` is read as zero (and said so in :attr:`Calibration.warnings`).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from isocorrect.calibrate.tomlw import dumps as toml_dumps
from isocorrect.errors import InputError
from isocorrect.io.inputs import check_regular, parse_document
from isocorrect.io.write import atomic_write, to_plain
from isocorrect.messages import Message, warning

#: The schema version this isocorrect writes and reads.
SCHEMA_VERSION = 1
KIND = "isocorrect-calibration"
METHODS = ("reference", "limb-angle", "gravity", "points", "manual")


class OffsetNumbers:
    """What follows from E, φ, their covariance and the arm length (for a calibration
    and for the estimate that makes one)."""

    E: float
    phi_deg: float
    arm_length_m: float
    cov: np.ndarray

    @property
    def d_cm(self) -> float:
        """Offset distance d = E · l_e, cm."""
        return self.E * self.arm_length_m * 100.0

    @property
    def E_stderr(self) -> float:
        """Standard error of E (√cov[0, 0])."""
        return float(math.sqrt(max(self.cov[0, 0], 0.0)))

    @property
    def phi_stderr_deg(self) -> float:
        """Standard error of φ, deg (√cov[1, 1])."""
        return float(math.sqrt(max(self.cov[1, 1], 0.0)))


@dataclass
class Calibration(OffsetNumbers):
    """An offset calibration: E, φ and how well they are known.

    Attributes
    ----------
    E : float
        Relative offset d / l_e (dimensionless, 0 ≤ E < 1).
    phi_deg : float
        Direction of the joint centre seen from the ergometer axis, model frame, deg.
    cov : ndarray, shape (2, 2)
        Covariance of (E, phi_deg), in (1, deg) units.
    arm_length_m : float
        Axis-to-pad distance l_e the calibration was made with, m.
    angle_frame : str
        Name of the angle frame the calibration runs were read in (φ is in
        the model frame reached through it; apply must use the same frame).
    method : str
        ``reference``, ``limb-angle``, ``gravity`` or ``manual``.
    frame : dict
        ``{"name", "sign", "zero_deg"}`` of that frame, when known.
    interval : dict
        ``level`` and 95 % bounds ``E``, ``phi_deg``, ``d_cm`` (lists [lo, hi]).
    fit : dict
        Fit quality: ``residual_rms_nm``, ``noise_floor_nm``, ``n_samples``, ``n_eff``...
    gravity : dict or None
        ``mgl_nm`` and ``mgl_interval_nm`` for the gravity method.
    anatomy : dict or None
        ``anterior_cm``, ``superior_cm``: the joint centre relative to the
        axis for the knee set-up (+x anterior, +y superior).
    identifiable : bool
        False when the data could not pin E and φ and the file was forced.
    warnings : list of Message
        Read from a file, each has the code ``calibrate.file_warning`` (the file keeps the
        words only), or ``calibrate.no_covariance`` when the file gives no covariance.
    provenance : dict
    schema_version : int
    path : Path or None
        The file it was read from.
    """

    E: float
    phi_deg: float
    cov: np.ndarray
    arm_length_m: float
    angle_frame: str = "model"
    method: str = "manual"
    frame: dict[str, Any] = field(default_factory=dict)
    interval: dict[str, Any] = field(default_factory=dict)
    fit: dict[str, Any] = field(default_factory=dict)
    gravity: dict[str, Any] | None = None
    anatomy: dict[str, Any] | None = None
    identifiable: bool = True
    warnings: list[Message] = field(default_factory=list)
    provenance: dict[str, Any] = field(default_factory=dict)
    schema_version: int = SCHEMA_VERSION
    path: Path | None = None

    @property
    def d_m(self) -> float:
        """Offset distance d = E · l_e, m."""
        return self.E * self.arm_length_m

    @property
    def phi_rad(self) -> float:
        """φ in radians (model frame)."""
        return math.radians(self.phi_deg)

    def model_params(self) -> dict[str, float]:
        """``{"E", "phi_deg", "arm_length_m"}`` for :class:`isocorrect.physics.model.Model`."""
        return {"E": float(self.E), "phi_deg": float(self.phi_deg),
                "arm_length_m": float(self.arm_length_m)}

    # -- serialisation --------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The file content as a nested dict (JSON/TOML ready; ``None`` values dropped)."""
        doc: dict[str, Any] = {
            "schema_version": int(self.schema_version),
            "kind": KIND,
            "method": self.method,
            "E": float(self.E),
            "phi_deg": float(self.phi_deg),
            "arm_length_m": float(self.arm_length_m),
            "d_cm": float(self.d_cm),
            "cov": np.asarray(self.cov, dtype=float).tolist(),
            "angle_frame": self.angle_frame,
            "identifiable": bool(self.identifiable),
            "warnings": [str(w) for w in self.warnings],
            "frame": _clean(self.frame) or None,
            "interval": _clean(self.interval) or None,
            "fit": _clean(self.fit) or None,
            "gravity": _clean(self.gravity) if self.gravity else None,
            "anatomy": _clean(self.anatomy) if self.anatomy else None,
            "provenance": _clean(self.provenance) or None,
        }
        return {k: v for k, v in doc.items() if v is not None}

    def dumps(self, fmt: str = "toml") -> str:
        """The file text, ``toml`` or ``json``."""
        doc = self.to_dict()
        if fmt == "json":
            return json.dumps(doc, indent=2) + "\n"
        if fmt == "toml":
            return toml_dumps(doc, header=(
                "isocorrect offset calibration (schema version 1).\n"
                "E = d / l_e; phi_deg: direction of the joint centre from the ergometer axis,\n"
                "model frame (x horizontal, y up, counter-clockwise). cov: covariance of\n"
                "(E, phi_deg). Read with isocorrect.calibrate.schema.load_calibration;\n"
                "documented in docs/calibration-file.md."))
        raise ValueError(f"unknown calibration format {fmt!r}")

    def write(self, path: str | Path, fmt: str | None = None) -> Path:
        """Write atomically; format from the suffix (``.json`` → JSON, else TOML)."""
        path = Path(path)
        fmt = fmt or ("json" if path.suffix.lower() == ".json" else "toml")
        text = self.dumps(fmt)

        def writer(tmp: Path) -> None:
            tmp.write_text(text, encoding="utf-8")

        return atomic_write(path, writer)

    @classmethod
    def from_dict(cls, doc: dict[str, Any], path: str | Path | None = None) -> "Calibration":
        """Validate a parsed file and build the object.

        Raises
        ------
        InputError
            Missing or unknown schema version, missing keys, values out of range.
        """
        where = None if path is None else str(path)

        def bad(msg: str) -> InputError:
            return InputError(f"not a usable calibration file: {msg}", path=where)

        _check_version(doc, bad)
        ver = doc["schema_version"]
        kind = doc.get("kind", KIND)
        if kind != KIND:
            raise bad(f"kind = {kind!r}, expected {KIND!r}")
        for key in ("E", "phi_deg", "arm_length_m"):
            if key not in doc:
                raise bad(f"missing key {key!r}")

        def num(key: str, value: Any) -> float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise bad(f"{key} = {value!r} is not a number")
            v = float(value)
            if not math.isfinite(v):
                raise bad(f"{key} = {value!r} is not finite")
            return v

        E = num("E", doc["E"])
        phi = num("phi_deg", doc["phi_deg"])
        arm = num("arm_length_m", doc["arm_length_m"])
        if not 0.0 <= E < 1.0:
            raise bad(f"E = {E:g} is out of range 0 <= E < 1")
        if arm <= 0:
            raise bad(f"arm_length_m = {arm:g} must be positive")
        warnings = doc.get("warnings", [])
        if not isinstance(warnings, list) or not all(isinstance(w, str) for w in warnings):
            raise bad("warnings must be a list of strings")
        warnings = [warning("calibrate.file_warning", w) for w in warnings]
        cov = _covariance(doc, bad, warnings)
        frame = doc.get("frame", {})
        angle_frame = doc.get("angle_frame", frame.get("name", "model") if isinstance(frame, dict)
                              else "model")
        if not isinstance(angle_frame, str):
            raise bad("angle_frame must be a string")
        method = doc.get("method", "manual")
        if method not in METHODS:
            raise bad(f"method = {method!r}: expected one of {', '.join(METHODS)}")
        for key in ("frame", "interval", "fit", "gravity", "anatomy", "provenance"):
            if key in doc and not isinstance(doc[key], dict):
                raise bad(f"{key} must be a table")
        identifiable = doc.get("identifiable", True)
        if not isinstance(identifiable, bool):
            raise bad("identifiable must be true or false")
        return cls(E=E, phi_deg=phi, cov=cov, arm_length_m=arm, angle_frame=angle_frame,
                   method=method, frame=dict(doc.get("frame", {})),
                   interval=dict(doc.get("interval", {})), fit=dict(doc.get("fit", {})),
                   gravity=doc.get("gravity"), anatomy=doc.get("anatomy"),
                   identifiable=identifiable, warnings=warnings,
                   provenance=dict(doc.get("provenance", {})), schema_version=ver,
                   path=None if path is None else Path(path))


def _check_version(doc: Any, bad) -> None:
    """Refuse a document that is not a table or has no readable schema version."""
    if not isinstance(doc, dict):
        raise bad("the top level is not a table")
    if "schema_version" not in doc:
        raise bad("no schema_version (expected schema_version = 1)")
    ver = doc["schema_version"]
    if isinstance(ver, bool) or not isinstance(ver, int):
        raise bad(f"schema_version = {ver!r} is not an integer")
    if ver != SCHEMA_VERSION:
        if ver > SCHEMA_VERSION:
            raise bad(f"schema_version {ver} is newer than this isocorrect reads "
                      f"({SCHEMA_VERSION}); upgrade isocorrect")
        raise bad(f"unknown schema_version {ver} (this isocorrect reads {SCHEMA_VERSION})")


def _covariance(doc: dict, bad, warnings: list[Message]) -> np.ndarray:
    """The file's covariance of (E, phi_deg), checked; zeros (and a warning appended to
    ``warnings``) when it gives none."""
    if "cov" in doc:
        try:
            cov = np.asarray(doc["cov"], dtype=float)
        except (TypeError, ValueError):
            raise bad("cov is not a 2×2 array of numbers") from None
        if cov.shape != (2, 2) or not np.all(np.isfinite(cov)):
            raise bad("cov must be a 2×2 array of finite numbers (covariance of E, phi_deg)")
        if abs(cov[0, 1] - cov[1, 0]) > 1e-9 * max(1.0, float(np.abs(cov).max())):
            raise bad("cov is not symmetric")
        if cov[0, 0] < 0 or cov[1, 1] < 0:
            raise bad("cov has a negative variance")
    else:
        cov = np.zeros((2, 2))
        warnings.append(warning("calibrate.no_covariance", "the calibration file gives no "
                                "covariance: E and phi are treated as exact"))
    return cov


def _clean(obj: Any) -> Any:
    """numpy → Python, drop None values, recursively."""
    return to_plain(obj, drop_none=True)


def loads_calibration(text: str, fmt: str, path: str | Path | None = None) -> Calibration:
    """Parse calibration text (``toml`` or ``json``)."""
    where = None if path is None else str(path)
    doc = parse_document(text, "json" if fmt == "json" else "toml", where)
    return Calibration.from_dict(doc, path=path)


def load_calibration(path: str | Path) -> Calibration:
    """Read a calibration file written by ``isocorrect estimate-offset`` (or by hand).

    Parameters
    ----------
    path : path
        ``.toml`` or ``.json``; other suffixes are tried as TOML, then JSON.

    Returns
    -------
    Calibration
        With ``E``, ``phi_deg``, ``cov`` (2×2, of (E, phi_deg)), ``arm_length_m``,
        ``angle_frame``, ``method`` and ``d_cm``.

    Raises
    ------
    InputError
        The file is missing, unreadable, not TOML/JSON, of an unknown schema
        version, or holds values out of range. One line naming the file.
    """
    path = Path(path)
    if not os.path.lexists(path):
        raise InputError("calibration file not found", path=path)
    check_regular(path)  # a FIFO or device is refused before it is opened (never blocks)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise InputError("calibration file not found", path=path) from None
    except OSError as exc:
        raise InputError(f"cannot read calibration file: {exc.strerror}", path=path) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError("calibration file is not UTF-8 text", path=path) from None
    suffix = path.suffix.lower()
    if suffix == ".json":
        return loads_calibration(text, "json", path)
    if suffix == ".toml":
        return loads_calibration(text, "toml", path)
    try:
        return loads_calibration(text, "toml", path)
    except InputError as exc:
        if "not valid TOML" not in exc.message:
            raise
        return loads_calibration(text, "json", path)


__all__ = ["Calibration", "load_calibration", "loads_calibration", "SCHEMA_VERSION"]
