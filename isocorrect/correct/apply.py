"""The correction pipeline: a session in, corrected torque with bounds and outcomes out.

Pipeline (:func:`correct_session`)
----------------------------------
1. Kinematics of the arm from the session (α, α̇ as read; α̈ from the
   velocity smoothed over 20 ms).
2. Corrected torque: the exact closed-form inverse of the model,
   ``C = Model.inverse(kin, R)``. The model states what the ergometer already
   did to its reading (``gravity_model``): with a reading gravity-corrected by
   a weighing, the inverse gives C = R/V + ΔG (DESIGN §2); with ``none`` it
   adds the limb's weight m g l_G cos β back. A reading that is NOT
   gravity-corrected from a file holding the machine's own per-degree table
   (CON-TREX, "gravity off") has that table removed (``table_in_reading``,
   the default there and what ``--gravity table`` means for such a file):
   the table is the machine's passive weighing with the offset present,
   G_table = −V m g l_G cos β (arm and pad included), so
   C = (R − G_table)/V (+ other effects) with no limb mass.
   :meth:`ApplySettings.gravity_for` decides, and says why (notes, warnings).
3. Per-sample columns: the offset correction factor T = V (reading = T × muscle
   torque for the offset alone), the gravity part of the correction (C minus
   the inverse of the same model without gravity: ΔG with a weighing, the
   whole limb weight with ``none``, −G_table/V with the table removed), the
   angles in the model frame and in the file's own, the corrected torque and its bounds
   (:mod:`isocorrect.correct.uncertainty`), the repetition, the phase and a
   constant-velocity flag (:mod:`isocorrect.correct.reps`).
4. Per movement: peak torque, angle of peak, work and mean power, raw (reading
   over the arm angle α) and corrected (corrected torque over the limb angle
   β), the corrected ones with bounds; cw/ccw peak ratios.

:class:`ApplySettings` gathers everything the command line can set and builds
the model and the uncertainty for each file (the gravity table, for instance,
comes from the file itself); :func:`correct_file` reads, corrects and returns;
:func:`write_result` writes the per-sample and per-movement tables
atomically, each with its provenance record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from isocorrect.correct import reps as _reps
from isocorrect.correct.uncertainty import monte_carlo_bounds, nonlinearity_index, use_monte_carlo
from isocorrect.correct.uncertainty import (Uncertainty, estimate_noise_sd, noise_min_samples,
                                            noise_correlation_samples,
                                            perturbed_models, propagate)
from isocorrect.errors import InputError, ParameterError, UsageError
from isocorrect.units import DEG

#: Per-sample output columns, in order.
#:
#: ``angle_deg``/``limb_angle_deg`` are in the model frame, ``angle_file_deg``/
#: ``limb_angle_file_deg`` the same angles in the file's own frame (``Session.frame``,
#: named in the provenance). ``gravity_residual_nm`` is the gravity part of the
#: correction: the corrected torque minus that of the same model without gravity.
#: With a weighing it is the residual ΔG the ergometer left; with ``none`` it is
#: the whole limb weight m g l_G cos β added back; with the file's table removed
#: (``table_in_reading``) it is −G_table/V.
SAMPLE_COLUMNS = ("time_s", "angle_deg", "angle_file_deg", "velocity_deg_s", "torque_raw_nm",
                  "correction_factor", "gravity_residual_nm", "torque_corrected_nm",
                  "torque_lo_nm", "torque_hi_nm", "torque_sd_nm", "limb_angle_deg",
                  "limb_angle_file_deg", "rep", "movement", "phase", "constant_velocity")

#: The ergometer gravity models ``--gravity`` accepts (see :meth:`ApplySettings.gravity_for`).
GRAVITY_MODELS = ("none", "perfect", "weigh", "table", "table_in_reading")

#: The limb's gravity parameters (unused when the file's own table is removed).
LIMB_PARAMS = ("limb_mass_kg", "limb_com_m", "weigh_angle_deg")

#: Moving-average window for the peak of isometric contractions, s.
ISO_PEAK_SMOOTH_S = 0.3

#: File extensions a folder scan picks up by default.
READABLE_EXTENSIONS = (".csv", ".tsv", ".txt", ".ctm", ".parquet", ".pq", ".dat")


# -- reading -------------------------------------------------------------------

OWN_COLUMNS = ("time_s", "angle_deg", "velocity_deg_s", "torque_nm")


def _own_layout_header(path: Path) -> tuple[int, dict] | None:
    """(comment lines to skip, provenance) when ``path`` is a comma-separated table in
    isocorrect's own column names (what ``simulate`` and ``apply`` write), else None."""
    import json

    from isocorrect.io.write import PROVENANCE_PREFIX

    if path.suffix.lower() != ".csv":
        return None
    try:
        with open(path, "rb") as fh:
            skip, prov = 0, {}
            for raw in fh:
                if raw.startswith(b"#"):
                    line = raw.decode("utf-8", "replace")
                    if line.startswith(PROVENANCE_PREFIX):
                        try:
                            prov = json.loads(line[len(PROVENANCE_PREFIX):])
                        except ValueError:
                            pass
                    skip += 1
                    continue
                header = [h.strip().strip('"') for h in raw.decode("utf-8", "replace").split(",")]
                break
            else:
                return None
    except OSError:
        return None
    if not all(c in header for c in OWN_COLUMNS) or len(set(header)) != len(header):
        return None
    return skip, prov


def _to_numpy(col) -> np.ndarray:
    """A pyarrow column as numpy; dictionary-encoded text as a fixed-width str array."""
    from isocorrect.io.arrow import to_numpy

    return to_numpy(col)


class _Columns(dict):
    """The little of a DataFrame that :func:`session_from_frame` uses, over numpy arrays."""

    attrs: dict = {}

    @property
    def columns(self):
        return list(self)

    def __getitem__(self, key):
        return _Column(dict.__getitem__(self, key))


class _Column:
    def __init__(self, values):
        self.values = values

    def to_numpy(self, dtype=None):
        return self.values if dtype is None else self.values.astype(dtype, copy=False)


def _fast_read(path: Path, skip: int, prov: dict):
    """Read a table in isocorrect's own layout with pyarrow (model frame, SI after deg → rad).

    Returns None when pyarrow cannot parse it (the full reader then reports the problem).
    """
    import pyarrow as pa
    import pyarrow.csv as pcsv

    from isocorrect.io.session import session_from_frame
    from isocorrect.io.write import file_sha256

    from concurrent.futures import ThreadPoolExecutor

    wanted = [*OWN_COLUMNS, "reference_torque_nm", "limb_angle_deg", "set", "rep", "phase",
              "speed_dps", "torque_level_nm"]
    hasher = ThreadPoolExecutor(max_workers=1)  # the input's SHA-256 while pyarrow parses it
    sha = hasher.submit(file_sha256, path)
    hasher.shutdown(wait=False)
    try:
        table = pcsv.read_csv(path, read_options=pcsv.ReadOptions(skip_rows=skip,
                                                                  block_size=1 << 22),
                              convert_options=pcsv.ConvertOptions(
                                  include_columns=wanted, include_missing_columns=False,
                                  auto_dict_encode=True))
        present = set(table.column_names)
        wanted = [c for c in wanted if c in present]
        for c in OWN_COLUMNS:
            t = table.schema.field(c).type
            if not (pa.types.is_floating(t) or pa.types.is_integer(t)) or table.column(c).null_count:
                return None
        if table.num_rows < 2:
            return None
        df = _Columns({c: _to_numpy(table.column(c)) for c in wanted})
    except Exception:
        return None
    dialect = "plain"
    if prov.get("tool") == "isocorrect":
        dialect = "simulated" if prov.get("command") == "simulate" else "isocorrect"
    s = session_from_frame(df, source=path, dialect=dialect)
    from isocorrect.io.session import angle_range_warning

    w = angle_range_warning(s.alpha_rad)
    if w:
        s.warnings.append(w)
    s.gravity_corrected = True if dialect == "simulated" else None
    s.provenance = prov
    s.sha256 = sha.result()
    s.frame = {"name": "model", "sign": 1.0, "zero_deg": 0.0,
               "description": "model frame already (isocorrect's own columns)"}
    return s


def load_session(path, *, columns: dict[str, str] | None = None, angle_frame: str | None = None,
                 units: dict[str, str] | None = None, fallback_angle_frame: str | None = None):
    """Read one file into a :class:`~isocorrect.io.session.Session`.

    Tables in isocorrect's own column names (``time_s, angle_deg,
    velocity_deg_s, torque_nm``: what ``simulate`` writes) are read with
    pyarrow directly when no override is given; everything else, and any such
    table pyarrow cannot parse, goes through
    :func:`isocorrect.io.readers.read_session` (every dialect, personal data
    left out).

    ``fallback_angle_frame`` (a calibration's frame) is used only for a plain
    table that has no frame of its own (read in the model frame by default, and
    not written by isocorrect); vendor exports keep their own frames and
    ``angle_frame`` overrides every file.

    Raises
    ------
    InputError
        Unreadable or unusable file (the message names it).
    """
    path = Path(path)
    if path.is_file() and path.stat().st_size == 0:
        raise InputError("the file is empty (0 bytes)", path=path)
    fallback = fallback_angle_frame not in (None, "", "model")
    if str(path) != "-" and not (columns or angle_frame or units or fallback):
        head = _own_layout_header(path)
        if head is not None:
            s = _fast_read(path, *head)
            if s is not None:
                return s
    from isocorrect.io.readers import read_session

    s = read_session(path, columns=columns, angle_frame=angle_frame, units=units,
                     include_personal=False,
                     default_angle_frame=fallback_angle_frame if fallback else None)
    if not s.sha256:
        from isocorrect.io.write import file_sha256

        s.sha256 = file_sha256(path)
    return s


# -- settings -------------------------------------------------------------------

@dataclass
class ApplySettings:
    """Everything that decides a correction, picklable (one instance serves a batch).

    Attributes
    ----------
    params : dict
        Model parameters by their public names (``E``, ``phi_deg``,
        ``arm_length_m``, ``limb_mass_kg``, ``limb_com_m``, ``weigh_angle_deg``,
        strap/friction/inertia parameters...).
    sd : dict
        Parameter name → SD (same units).
    blocks : list of (names, cov)
        Correlated uncertainties, e.g. (("E", "phi_deg"), calibration cov).
    effects : tuple of str
        Effects beyond offset and gravity (``strap``, ``friction``, ``inertia``).
    gravity : str or None
        What the ergometer did about gravity (``none|perfect|weigh|table``,
        or ``table_in_reading``); None: decided from the file, see
        :meth:`gravity_for` (a file that is not gravity-corrected but holds
        the machine's table has that table removed from its reading).
    noise_nm : float or None
        Sensor noise SD (None: estimated per file).
    level : float
        Coverage of the bounds.
    columns, angle_frame, units
        Passed to the reader.
    peak_smooth_s : float
        Savitzky–Golay (cubic) window for peak torque, s: the time bound; a
        dynamic movement's window also spans at most 3° of rotation
        (:func:`isocorrect.correct.reps.peak_widths`).
    notes : list of str
        Where the values came from (calibration file, anthropometric table).
    include_personal : bool
        Keep a personal prefix of the input's file name (a Cybex export's
        subject name) in the summary and provenance (default False).
    calibration_sha256 : str or None
        SHA-256 of the calibration file the offset came from (recorded in the
        provenance; part of :meth:`fingerprint`).
    sources : dict
        Parameter name → how the user gave it, as they typed it (``{"E":
        "--offset-cm 30 with --arm-length-cm 40"}``); only for the words of
        the warnings about implausible values (:func:`plausibility_warnings`).
    """

    params: dict[str, Any] = field(default_factory=dict)
    sd: dict[str, float] = field(default_factory=dict)
    blocks: list[tuple[tuple[str, ...], Any]] = field(default_factory=list)
    effects: tuple[str, ...] = ()
    gravity: str | None = None
    noise_nm: float | None = None
    level: float = 0.95
    columns: dict[str, str] | None = None
    angle_frame: str | None = None
    units: dict[str, str] | None = None
    calibration_angle_frame: str | None = None
    peak_smooth_s: float = 0.1
    notes: list[str] = field(default_factory=list)
    include_personal: bool = False
    calibration_sha256: str | None = None
    sources: dict[str, str] = field(default_factory=dict)

    def fingerprint(self) -> dict[str, Any]:
        """Everything in these settings that changes an output, JSON-friendly.

        Model parameters, their SDs and covariance blocks, effects, gravity
        model, noise, coverage, reader options, peak smoothing, whether personal
        name prefixes are kept, the calibration file's hash, and the tool
        version. Recorded in every output's provenance (``settings``), so that a
        batch redoes a file whose outputs were made with other settings.
        """
        from isocorrect import __version__
        from isocorrect.io.write import to_plain

        return to_plain({
            "params": self.params, "sd": self.sd,
            "blocks": [[list(names), cov] for names, cov in self.blocks],
            "effects": list(self.effects), "gravity": self.gravity,
            "noise_nm": self.noise_nm, "level": self.level, "columns": self.columns,
            "angle_frame": self.angle_frame, "units": self.units,
            "calibration_angle_frame": self.calibration_angle_frame,
            "peak_smooth_s": self.peak_smooth_s, "include_personal": self.include_personal,
            "calibration_sha256": self.calibration_sha256, "version": __version__,
        }, sort_keys=True)

    def fingerprint_sha256(self) -> str:
        """SHA-256 of :meth:`fingerprint` (canonical JSON: sorted keys)."""
        import hashlib
        import json

        text = json.dumps(self.fingerprint(), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()

    def gravity_for(self, session) -> tuple[str, list[str], list[str]]:
        """The ergometer's gravity model for one session, with the notes and
        warnings that say why.

        Rules (DESIGN §2; R the file's reading, M the torque on the arm):

        - the file is NOT gravity-corrected (``session.gravity_corrected`` is
          False) and holds the machine's own per-degree table: by default, and
          with ``gravity = "table"``, the table is removed from the reading,
          ``table_in_reading``: C = (R − G_table(α))/V (+ other effects). The
          table is the machine's passive weighing with the offset present,
          −V m g l_G cos β (arm and pad included), so no limb mass is used;
        - the file IS corrected by its table: ``table`` keeps its meaning
          R = M − G_table (the limb weight modelled with ``limb_mass_kg``);
        - not corrected, no table: ``none`` (the limb weight m g l_G cos β is
          added back; without a limb mass it stays in the torque, and
          :func:`correct_session` warns);
        - the file does not say (Cybex/HUMAC, plain tables): ``perfect``, with
          a warning that this was assumed;
        - corrected: ``perfect`` (C = R/V + ΔG with a limb mass, R/V without).

        Returns
        -------
        (gravity_model, notes, warnings)

        Raises
        ------
        ParameterError
            Unknown gravity model.
        InputError
            A table asked for but the file has none.
        """
        notes: list[str] = []
        warns: list[str] = []
        has_mass = float(self.params.get("limb_mass_kg", 0.0) or 0.0) > 0
        has_table = session.gravity_table is not None
        corrected = session.gravity_corrected
        gravity = self.gravity
        removed = ("the file is not gravity-corrected, so the machine's own gravity table (its "
                   "passive weighing per degree, arm and pad included) is removed from the "
                   "reading: C = (R − G_table)/V; no limb mass needed")
        if gravity is None:
            if corrected is False and has_table:
                gravity = "table_in_reading"
                notes.append(removed + (" (the limb mass given is not used; --gravity none "
                                        "would add m·g·l_G·cos β back instead)" if has_mass
                                        else ""))
            elif corrected is False:
                gravity = "none"
            else:
                gravity = "perfect"
                if corrected is None:
                    warns.append(
                        "the file does not say whether the ergometer removed the limb's "
                        "weight: assumed it did, as a perfect weighing (--gravity perfect"
                        + (", C = R/V + ΔG" if has_mass else "; without a limb mass C = R/V")
                        + "); if it did not, the weight stays in the corrected torque: give "
                        "--gravity none with the limb (or --gravity weigh/table) to state it")
        gravity = str(gravity).lower()
        if gravity not in GRAVITY_MODELS:
            raise ParameterError(f"--gravity {gravity!r}: choose none, perfect, weigh or table")
        if gravity in ("table", "table_in_reading") and not has_table:
            raise InputError(f"--gravity {gravity}: this file holds no gravity table",
                             path=session.source)
        if gravity == "table_in_reading" and corrected is True:
            # the machine already removed its table: removing it again doubles the weight
            raise ParameterError(
                "gravity model 'table_in_reading' removes the file's table from the reading, "
                "but the file says its reading is already gravity-corrected; use 'table'",
                path=session.source)
        if gravity == "table" and corrected is False:
            gravity = "table_in_reading"
            notes.append("--gravity table: " + removed
                         + (" (--limb-mass-kg/--limb-com-cm given are not used)" if has_mass
                            else ""))
        elif gravity == "table" and corrected is None:
            warns.append("the file does not say whether its gravity table was applied: taken "
                         "as applied (R = M − G_table), the limb weight modelled from the mass")
        return gravity, notes, warns

    def model_for(self, session):
        """The model for one session (its gravity table when the gravity model uses it;
        see :meth:`gravity_for`).

        Raises
        ------
        InputError
            ``table`` asked for but the file has no gravity table.
        ParameterError
            Bad parameter values (E ≥ 1, negative mass...), or ``weigh`` or a
            table applied by the machine without a limb mass.
        """
        from isocorrect.model import Model

        params = dict(self.params)
        gravity, _, _ = self.gravity_for(session)
        has_mass = float(params.get("limb_mass_kg", 0.0) or 0.0) > 0
        if gravity in ("weigh", "table") and not has_mass:
            raise ParameterError(
                f"--gravity {gravity} needs the limb: give --limb-mass-kg and --limb-com-cm "
                "(or --body-mass-kg with a segment length)")
        effects = ["offset"]
        if gravity == "table_in_reading":
            for k in LIMB_PARAMS:
                params.pop(k, None)
        if has_mass or gravity != "perfect":
            effects.append("gravity")
            params["gravity_model"] = gravity
            if gravity in ("table", "table_in_reading"):
                params["gravity_table"] = session.gravity_table
        else:
            for k in LIMB_PARAMS:
                params.pop(k, None)
        effects.extend(e for e in self.effects if e not in effects)
        return Model(effects, **params)

    def uncertainty(self, model=None) -> Uncertainty:
        """The :class:`Uncertainty` of these settings; for ``model``, without the SDs of
        the limb when that model does not use the limb (no gravity effect, or the
        file's own table removed: ``table_in_reading``)."""
        sd = self.sd
        if model is not None and ("gravity" not in model.names
                                  or model.params.get("gravity_model") == "table_in_reading"):
            sd = {k: v for k, v in sd.items() if k not in LIMB_PARAMS}
        return Uncertainty.build(sd, self.blocks, self.noise_nm, self.level)


# -- the result -------------------------------------------------------------------

@dataclass
class CorrectionResult:
    """What :func:`correct_session` returns.

    Attributes
    ----------
    columns : dict of ndarray
        The per-sample table (:data:`SAMPLE_COLUMNS`); :attr:`samples` as a DataFrame.
    rep_columns : dict of ndarray
        One entry per movement (see :mod:`isocorrect.correct.reps`);
        :attr:`reps` as a DataFrame.
    summary : dict
        Machine summary: model, noise, ratios, counts, warnings.
    provenance : dict
        Record written with every output.
    model : Model
    """

    columns: dict[str, np.ndarray]
    rep_columns: dict[str, np.ndarray]
    summary: dict[str, Any]
    provenance: dict[str, Any]
    model: Any
    _samples: Any = None
    _reps: Any = None

    @property
    def samples(self):
        """Per-sample table as a pandas DataFrame."""
        if self._samples is None:
            import pandas as pd

            self._samples = pd.DataFrame(self.columns)
        return self._samples

    @property
    def reps(self):
        """Per-movement table as a pandas DataFrame."""
        if self._reps is None:
            import pandas as pd

            self._reps = pd.DataFrame(self.rep_columns)
        return self._reps

    def rep_records(self) -> list[dict[str, Any]]:
        """Per-movement rows as JSON-friendly dicts (NaN → None)."""
        keys = list(self.rep_columns)
        n = len(self.rep_columns[keys[0]]) if keys else 0
        out = []
        for i in range(n):  # per movement
            row = {}
            for k in keys:
                v = self.rep_columns[k][i]
                v = v.item() if hasattr(v, "item") else v
                if isinstance(v, float) and not math.isfinite(v):
                    v = None
                row[k] = v
            out.append(row)
        return out


def _map_threads(fn, args: list[tuple], parallel: bool) -> list:
    """``[fn(*a) for a in args]``, on a few threads when ``parallel``."""
    if not parallel or len(args) < 2:
        return [fn(*a) for a in args]
    import os
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=min(len(args), os.cpu_count() or 1, 4)) as ex:
        return list(ex.map(lambda a: fn(*a), args))


def _blocks(x: np.ndarray, n_blocks: int, size: int) -> np.ndarray:
    """``n_blocks`` evenly spaced contiguous blocks of ``x`` (for a noise estimate), joined.

    The joins are jumps the estimator's outlier rule leaves out.
    """
    starts = np.linspace(0, x.size - size, n_blocks).astype(int)
    return x[(starts[:, None] + np.arange(size)[None, :]).ravel()]


def _without_gravity(model):
    from isocorrect.model import Model

    keep = [e for e in model.effects if e.name != "gravity"]
    specs = Model._specs(keep)
    params = {k: v for k, v in model.params.items() if k in specs}
    if "offset" not in [e.name for e in keep]:
        params.pop("E", None)
    return Model(keep, **params)


def correct_session(session, model, uncertainty: Uncertainty | None = None, *,
                    peak_smooth_s: float = 0.1, kin_smooth_s: float = 0.02,
                    notes: list[str] | None = None, warnings: list[str] | None = None,
                    include_personal: bool = False) -> CorrectionResult:
    """Correct one session, with error bounds and per-movement outcomes.

    Parameters
    ----------
    session : Session
        Samples in SI, model frame (from a reader).
    model : Model
        The physics to invert, including the ergometer's gravity model.
    uncertainty : Uncertainty, optional
        SDs/covariance of the parameters and the noise SD (None: parameters
        exact, noise estimated from the data).
    peak_smooth_s : float
        Savitzky–Golay (cubic) window for peak torque, s (at most; a dynamic
        movement's window also spans at most 3° of rotation).
    kin_smooth_s : float
        Velocity smoothing before it is differentiated for α̈, s.
    notes : list of str, optional
        Lines to keep in the summary (where the settings came from).
    warnings : list of str, optional
        Warnings to keep with the session's own (e.g. an assumed gravity model).
    include_personal : bool
        Keep a personal prefix of the input's file name (a Cybex export's
        subject name) in the summary and provenance; default: left out
        (:func:`public_input_name`).

    Returns
    -------
    CorrectionResult

    Raises
    ------
    ParameterError
        Parameters out of range, an uncertainty for a parameter not in the model.
    InputError
        A session with too few samples.
    """
    from isocorrect.io.write import provenance as _prov

    unc = uncertainty or Uncertainty()
    n = len(session)
    if n < 2:
        raise InputError(f"only {n} sample(s): nothing to correct", path=session.source)
    if "inertia" in model.names or any(e.has_reading_term for e in model.effects):
        kin = session.kinematics(smooth_s=kin_smooth_s)
    else:  # α̈ enters only through limb inertia: skip differentiating the velocity
        from isocorrect.kinematics import Kinematics

        kin = Kinematics(session.alpha_rad, session.alpha_dot_rad_s,
                         np.zeros(len(session)), session.time_s)
    r = np.asarray(session.torque_nm, dtype=float)
    if not np.all(np.isfinite(r)):
        i = int(np.flatnonzero(~np.isfinite(r))[0])
        raise InputError(f"torque is not finite at sample {i}", path=session.source)
    t = np.asarray(session.time_s, dtype=float)
    fs = session.sampling_rate_hz
    pert = perturbed_models(model, unc)
    # With a weighing (or none) and no friction, every gravity term is ∝ m·l_G, so
    # ∂C/∂m = ΔG_total/m and ∂C/∂l_G = ΔG_total/l_G exactly: no extra evaluation.
    scales_with_mgl = ("gravity" in model.names and "friction" not in model.names
                       and model.params.get("gravity_model") in ("none", "perfect", "weigh")
                       and not any(e.has_reading_term for e in model.effects))
    analytic = {name for name in unc.names
                if scales_with_mgl and name in ("limb_mass_kg", "limb_com_m")
                and float(model.params.get(name, 0.0) or 0.0) > 0}

    # the noise of a long session from 50 evenly spaced blocks of 2000 samples (its SD to
    # about 0.3 %): its cost stays bounded
    big = n > 100_000
    r_noise = _blocks(r, 50, 2000) if big else r
    v_noise = np.abs(kin.alpha_dot_rad_s) / DEG  # only slow stretches, or shorter windows
    v_noise = _blocks(v_noise, 50, 2000) if big else v_noise

    def evaluate(what, m_i, name):
        if what == "noise":
            return estimate_noise_sd(r_noise, fs, speed_dps=v_noise)
        if what == "tau":  # the noise's correlation length (work and power bounds)
            return noise_correlation_samples(r_noise, fs, speed_dps=v_noise)
        if what == "geometry":
            return m_i.geometry(kin.alpha_rad)
        if what == "beta":
            return m_i.inverse_and_limb_angle(kin, r)
        return m_i.inverse(kin, r)

    jobs = [("inverse", model, ""), ("geometry", model, "")]
    if "gravity" in model.names:
        jobs.append(("inverse", _without_gravity(model), ""))
    for (m_i, h), name in zip(pert, unc.names):
        if name not in analytic:
            jobs.append(("beta" if name in ("E", "phi_deg") else "inverse", m_i, name))
    side = [("tau", None, "")] + ([("noise", None, "")] if unc.noise_nm is None else [])
    # independent array programs (numpy releases the GIL): on threads for long sessions
    out = _map_threads(evaluate, jobs + side, parallel=n >= 100_000)
    side_out = dict(zip([j[0] for j in side], out[len(jobs):]))
    out = out[:len(jobs)]
    c, geom = out[0], out[1]
    beta = geom.beta_rad
    grav = c - out[2] if "gravity" in model.names else np.zeros(n)
    pert_out = dict(zip([j[2] for j in jobs[3 if "gravity" in model.names else 2:]],
                        out[3 if "gravity" in model.names else 2:]))

    warnings: list[str] = list(session.warnings) + list(warnings or [])
    warnings.extend(_gravity_warnings(session, model))
    noise_known = True
    if unc.noise_nm is None:
        noise = side_out["noise"]
        noise_source = "estimated from the data (Savitzky–Golay residual)"
        if not math.isfinite(noise):  # too short for the smoother: say so, claim nothing
            noise_known, noise = False, 0.0
            need = noise_min_samples(fs)
            why = (f"{n} samples are too few to estimate it, {need} are needed at {fs:g} Hz"
                   if need else "no regular sampling rate to estimate it from")
            noise_source = f"{why}; give --noise-nm"
            warnings.append(f"sensor noise not estimated: {why}; the error bounds leave it out"
                            + (" (parameters only)" if unc.names else " (no bounds given)")
                            + ": give --noise-nm to include it")
    else:
        noise = float(unc.noise_nm)
        noise_source = "given"
    # the noise's correlation length, for the noise part of the work and power bounds
    tau = side_out["tau"] if noise > 0 else 1.0
    if "friction" in model.names or any(e.has_reading_term for e in model.effects):
        delta = 1e-3
        gain = (model.inverse(kin, r + delta) - c) / delta  # ∂C/∂R, numerically
    else:
        gain = 1.0 / geom.V  # C = (R + G_erg + S ds/dα) / V + limb terms: ∂C/∂R = 1/V

    derivs, pert_c, pert_beta = [], [], []
    for (m_i, h), name in zip(pert, unc.names):
        if name in analytic:
            d_i = grav / float(model.params[name])
            derivs.append(d_i)
            pert_c.append(c + h * d_i)
            pert_beta.append(beta)
            continue
        res_i = pert_out[name]
        c_i, b_i = res_i if name in ("E", "phi_deg") else (res_i, beta)
        derivs.append((c_i - c) / h)
        pert_c.append(c_i)
        pert_beta.append(b_i)
    var = propagate(derivs, unc.cov) + (gain * noise) ** 2
    sd = np.sqrt(var)
    z = unc.z

    seg = _reps.segment(t, kin.alpha_dot_rad_s, c, session.extra, noise_nm=noise,
                        metadata=session.metadata)
    warnings.extend(seg.warnings)
    smooth_n = max(1, int(round(peak_smooth_s * fs)) | 1) if math.isfinite(fs) else 1
    iso_n = max(1, int(round(ISO_PEAK_SMOOTH_S * fs)) | 1) if math.isfinite(fs) else 1
    sm = dict(smooth_n=smooth_n, smooth_n_iso=iso_n)
    raw_o = _reps.outcomes(seg, kin.alpha_rad, r, t, **sm)
    cor_o = _reps.outcomes(seg, beta, c, t, **sm)
    pidx = cor_o["peak_index"]
    pert_o = []
    for c_i, b_i in zip(pert_c, pert_beta):  # at the base peak sample (envelope theorem)
        w_i, _ = _reps.work_values(seg, b_i, c_i, t)
        with np.errstate(invalid="ignore", divide="ignore"):
            p_i = np.where(cor_o["duration_s"] > 0, w_i / np.where(cor_o["duration_s"] > 0,
                                                               cor_o["duration_s"], 1.0), np.nan)
        pert_o.append({"peak_nm": _reps.peak_at(seg, c_i, pidx, **sm),
                       "peak_angle_deg": b_i[pidx] / DEG, "work_j": w_i, "power_w": p_i})
    hs = [h for _, h in pert]
    rep_cols, ratio_rows = _rep_table(seg, raw_o, cor_o, pert_o, hs, unc.cov, gain, noise, z, t,
                                     kin.alpha_rad, beta, derivs, tau=tau)
    # (E, φ) poorly known: first order misses the curvature; Monte Carlo bounds instead
    mc, nonlin = None, (nonlinearity_index(model, unc) if unc.names else 0.0)
    if use_monte_carlo(model, unc):
        noise_cols, noise_ratios = _rep_table(seg, raw_o, cor_o, pert_o, hs, 0.0 * unc.cov, gain,
                                              noise, z, t, kin.alpha_rad, beta, derivs, tau=tau)
        mc = monte_carlo_bounds(model, unc, kin, r, t, seg, c, np.abs(gain) * noise,
                                noise_cols, noise_ratios, smooth=sm)
        rep_cols.update(mc["rep_columns"])
        for row, (lo_r, hi_r) in zip(ratio_rows, mc["ratio_bounds"]):
            row["lo"], row["hi"] = lo_r, hi_r
        sd = mc["sd"]
    # the bounds are built on the smoothed peak; the recorded peak lies within them too
    rep_cols["peak_torque_hi_nm"] = np.maximum(rep_cols["peak_torque_hi_nm"],
                                               rep_cols["peak_torque_nm"])
    if not noise_known and not unc.names:  # nothing the bounds could cover: none claimed
        sd = np.full(n, np.nan)
        for key in ("peak_torque_lo_nm", "peak_torque_hi_nm", "work_lo_j", "work_hi_j",
                    "power_lo_w", "power_hi_w"):
            rep_cols[key] = np.full(seg.n_movements, np.nan)
        for row in ratio_rows:
            row["lo"] = row["hi"] = float("nan")
    # when and how fast the arm moved at the raw peak (the reading's own peak sample)
    raw_peak = np.asarray(raw_o["peak_index"], dtype=np.int64)
    rep_cols["time_of_peak_raw_s"] = t[raw_peak]
    rep_cols["velocity_at_peak_raw_dps"] = kin.alpha_dot_rad_s[raw_peak] / DEG
    rep_cols = _with_file_angles(rep_cols, session.frame)

    cols = {
        "time_s": t,
        "angle_deg": kin.alpha_rad / DEG,
        "angle_file_deg": file_angle_deg(session.frame, kin.alpha_rad / DEG),
        "velocity_deg_s": kin.alpha_dot_rad_s / DEG,
        "torque_raw_nm": r,
        "correction_factor": geom.V,
        "gravity_residual_nm": grav,
        "torque_corrected_nm": c,
        "torque_lo_nm": c - z * sd,
        "torque_hi_nm": c + z * sd,
        "torque_sd_nm": sd,
        "limb_angle_deg": beta / DEG,
        "limb_angle_file_deg": file_angle_deg(session.frame, beta / DEG),
        "rep": seg.rep.astype(np.int64),
        "movement": seg.movement.astype(np.int64),
        "phase": seg.phase,
        "constant_velocity": seg.constant_velocity.astype(np.int8),
    }
    name = public_input_name(session, include_personal)
    bounds_scope = _bounds_scope(unc, model, noise_known)
    if seg.n_movements == 0:
        warnings.append("no repetition found (no movement or contraction above the thresholds)")
    sd_params = unc.sd
    summary = {
        "input": name,
        "dialect": session.dialect,
        "frame": session.frame,
        "n_samples": n,
        "sampling_rate_hz": fs,
        "model": model.describe(),
        "uncertainty": unc.describe() | {"noise_nm": noise if noise_known else None,
                                         "noise_source": noise_source,
                                         "noise_correlation_samples": tau},
        # a model without gravity takes the reading as free of the limb's weight: perfect
        "gravity_model": model.params.get("gravity_model") if "gravity" in model.names
        else "perfect",
        "segmentation": seg.method,
        "n_movements": seg.n_movements,
        "n_repetitions": int(np.unique(seg.movement_rep[seg.movement_rep > 0]).size),
        "correction_factor_range": [float(np.min(geom.V)), float(np.max(geom.V))],
        "max_gravity_residual_nm": float(np.max(np.abs(grav))) if n else 0.0,
        "median_bound_halfwidth_nm": (float(np.median(z * sd)) if np.all(np.isfinite(sd))
                                      else None),
        "bounds_scope": bounds_scope,
        "ratios": ratio_rows,
        "notes": list(notes or []) + seg.notes,
        "warnings": warnings,
        "parameter_sd": sd_params,
    }
    summary["uncertainty"] = summary["uncertainty"] | {"nonlinearity_index": nonlin}
    if mc is not None:
        cols["torque_lo_nm"], cols["torque_hi_nm"] = mc["lo"], mc["hi"]
        summary["uncertainty"] = summary["uncertainty"] | mc["record"]
        summary["median_bound_halfwidth_nm"] = float(np.median(0.5 * (mc["hi"] - mc["lo"])))
        summary["notes"].append("Monte Carlo bounds: " + mc["record"]["resolution"])
    prov = _prov(command="apply", inputs={name: session.sha256}, model=model.describe(),
                 uncertainty=summary["uncertainty"], dialect=session.dialect,
                 frame=session.frame, gravity_model=summary["gravity_model"],
                 segmentation=seg.method, bounds_scope=bounds_scope, notes=summary["notes"],
                 warnings=warnings)
    return CorrectionResult(columns=cols, rep_columns=rep_cols, summary=summary,
                            provenance=prov, model=model)


def file_angle_deg(frame: dict, angle_model_deg):
    """An angle of the model frame in the file's own frame, degrees.

    ``angle_file = sign · α_model + zero_deg`` (the inverse of the reader's
    ``α_model = sign · (angle_file − zero_deg)``, :mod:`isocorrect.io.frames`),
    ``sign`` and ``zero_deg`` from ``Session.frame``. Applied to the limb angle
    β it gives the limb's anatomical angle in the file's convention (e.g. knee
    flexion, positive, for a Cybex export).

    Parameters
    ----------
    frame : dict
        ``Session.frame`` (``sign`` ±1, ``zero_deg``).
    angle_model_deg : array_like
        Angle in the model frame, degrees.

    Returns
    -------
    ndarray
        The same angle in the file's frame, degrees.
    """
    sign = float((frame or {}).get("sign", 1.0))
    zero = float((frame or {}).get("zero_deg", 0.0))
    return sign * np.asarray(angle_model_deg, dtype=float) + zero


def _with_file_angles(rep_cols: dict, frame: dict) -> dict:
    """The per-movement columns with the angles of peak also in the file's frame
    (``angle_of_peak_raw_file_deg``, ``angle_of_peak_limb_file_deg``), each after
    its model-frame column."""
    out = {}
    for k, v in rep_cols.items():
        out[k] = v
        if k in ("angle_of_peak_raw_deg", "angle_of_peak_limb_deg"):
            out[k.replace("_deg", "_file_deg")] = file_angle_deg(frame, v)
    return out


def public_input_name(session, include_personal: bool = False) -> str:
    """The input's file name as recorded in summaries and provenance.

    A Cybex/HUMAC export's name starts with the subject's name
    (``"Doe 10_59_09 AM 60 5 Left 1.csv"``); that prefix is personal data and is
    left out unless ``include_personal`` (``"10_59_09 AM 60 5 Left 1.csv"``). The
    input is identified by its SHA-256 in the provenance either way.
    """
    return session.public_name(include_personal)


def _bounds_scope(unc: Uncertainty, model, noise_known: bool = True) -> str:
    """One line saying what the error bounds cover (what was taken as exact)."""
    names = set(unc.names)
    exact = [n for n, label in (("E", "E"), ("phi_deg", "φ")) if n not in names]
    labels = {"E": "E", "phi_deg": "φ", "limb_mass_kg": "limb mass", "limb_com_m": "limb COM"}
    covered = ["sensor noise"] * noise_known + [labels.get(n, n) for n in unc.names]
    text = "bounds: " + (" and ".join(covered) if len(covered) < 3
                         else ", ".join(covered[:-1]) + " and " + covered[-1])
    if covered == ["sensor noise"]:
        text = "bounds: sensor noise only"
    if not noise_known:
        text = ("no bounds" if not covered else text) + (
            " (sensor noise unknown: too few samples to estimate it; give --noise-nm)")
    if exact:
        what = " and ".join("E" if n == "E" else "φ" for n in exact)
        text += (f"; {what} taken as exact (give --offset-sd-cm/--E-sd and --phi-sd-deg, or a "
                 "calibration file, to include them)")
    return text


#: Parameters with a dedicated ``apply`` option: name → (option, factor to the option's
#: unit, the option's unit). Every other effect parameter is given with ``--set NAME=VALUE``.
PARAMETER_OPTIONS = {
    "arm_length_m": ("--arm-length-cm", 100.0, "cm"),
    "limb_mass_kg": ("--limb-mass-kg", 1.0, "kg"),
    "limb_com_m": ("--limb-com-cm", 100.0, "cm"),
    "weigh_angle_deg": ("--weigh-angle-deg", 1.0, "deg"),
}


def _range_text(lo: float, hi: float, unit: str) -> str:
    u = "" if unit in ("1", "") else f" {unit}"
    if not math.isfinite(lo):
        return f"at most {hi:g}{u}"
    if not math.isfinite(hi):
        return f"at least {lo:g}{u}"
    return f"{lo:g}–{hi:g}{u}"


def plausibility_warnings(model, names, sources: dict[str, str] | None = None) -> list[str]:
    """One warning per parameter the user gave that lies outside its plausible range.

    The values are used as given (only E ≥ 1 and the other hard bounds are
    errors); each warning names the value, its unit, the plausible range from
    the effect catalogue (:meth:`Model.implausible`) and the command-line option
    the value came from, in that option's unit, so that a value typed in the
    wrong unit (metres into a cm option) is seen at once.

    Parameters
    ----------
    model : Model
        The model the session is corrected with.
    names : iterable of str
        The parameters the user gave (those not in ``model`` are skipped).
    sources : dict, optional
        Parameter name → how it was given (:attr:`ApplySettings.sources`);
        without an entry, the parameter's own option is named.

    Returns
    -------
    list of str
    """
    sources = sources or {}
    out = []
    specs = model.parameter_specs()
    for bad in model.implausible([n for n in names if n in specs]):
        n, v, (lo, hi) = bad.name, bad.value, bad.plausible
        src = sources.get(n)
        if n == "E":
            how = src or f"E = {v:g}"
            hint = ("check the units (cm)" if src and "--offset-cm" in src else
                    "E is the fraction d/l_e (0.05 for 2 cm on a 40 cm arm), not a percentage"
                    if src and src.startswith("--E") else "check where the offset came from")
            out.append(f"{how} gives E = {v:.3g}, outside the plausible "
                       f"{_range_text(lo, hi, '1')} (relative offset d/l_e): {hint}; the "
                       "value is used as given")
            continue
        if src:
            unit = "" if bad.unit in ("1", "") else f" {bad.unit}"
            out.append(f"{n} = {v:.3g}{unit} (from {src}) is outside the plausible "
                       f"{_range_text(lo, hi, bad.unit)} ({bad.description}); the value is "
                       "used as given")
            continue
        opt = PARAMETER_OPTIONS.get(n)
        if opt is not None:
            flag, k, unit = opt
            out.append(f"{flag} {v * k:g} is outside the plausible "
                       f"{_range_text(lo * k, hi * k, unit)} ({bad.description}): check the "
                       f"units ({unit}); the value is used as given")
        else:
            check = ("check the value (dimensionless)" if bad.unit in ("1", "")
                     else f"check the units ({bad.unit})")
            out.append(f"--set {n}={v:g} is outside the plausible "
                       f"{_range_text(lo, hi, bad.unit)} ({bad.description}): {check}; the "
                       "value is used as given")
    return out


def _gravity_warnings(session, model) -> list[str]:
    """Warnings when a reading that is not gravity-corrected keeps the limb's weight."""
    if session.gravity_corrected is not False:
        return []
    gm = model.params.get("gravity_model") if "gravity" in model.names else None
    mass = float(model.params.get("limb_mass_kg", 0.0) or 0.0) if gm else 0.0
    if gm == "table_in_reading" or (gm == "none" and mass > 0):
        return []
    size = ""
    if session.gravity_table is not None:
        size = (f" (up to {float(np.max(np.abs(np.asarray(session.gravity_table[1])))):.0f} "
                "N·m by the file's own table)")
    if gm in (None, "none"):
        hint = ("give --limb-mass-kg and --limb-com-cm (or --body-mass-kg)"
                + (", or --gravity table to remove the file's table" if size else ""))
        return [f"the file is not gravity-corrected and no limb mass was given: the limb's "
                f"weight stays in the corrected torque{size}; {hint}"]
    return [f"the file says its reading is not gravity-corrected, but gravity model {gm!r} "
            f"assumes the ergometer removed the limb's weight: it stays in the corrected "
            f"torque{size}"]




def _majority_phases(seg) -> np.ndarray:
    """Most frequent of con/ecc/iso among each movement's samples (``passive`` if none)."""
    if seg.movement_phase is not None:
        return np.asarray(seg.movement_phase, dtype=str)
    return _reps.majority_phases(seg.phase, seg.movement, seg.n_movements)


def _rep_table(seg, raw_o, cor_o, pert_o, hs, cov, gain, noise, z, t, alpha, beta, derivs,
               tau=None):
    k = seg.n_movements
    keys = ("peak_nm", "peak_angle_deg", "work_j", "power_w")
    d = {key: [(po[key] - cor_o[key]) / h for po, h in zip(pert_o, hs)] for key in keys}
    pidx = cor_o["peak_index"]
    var_peak = propagate(d["peak_nm"], cov) + (gain[pidx] * noise) ** 2 if k else np.zeros(0)
    # noise in the work: σ_n √(τ Σ (∂C/∂R Δβ)²), τ the noise's integrated correlation length
    # (samples, from the data: uncertainty.noise_correlation_samples)
    tau = (NOISE_CORRELATION_SAMPLES if tau is None else float(tau)) if noise > 0 else 1.0
    active = seg.active
    same = (seg.movement[1:] == seg.movement[:-1]) & active[1:] & active[:-1]
    incr = np.where(same, (gain[1:] * np.diff(beta)) ** 2, 0.0)
    cum = np.concatenate(([0.0], np.cumsum(incr)))
    w_noise = noise * np.sqrt(tau * (cum[seg.stops - 1] - cum[seg.starts])) if k else np.zeros(0)
    var_work = propagate(d["work_j"], cov) + w_noise ** 2 if k else np.zeros(0)
    dur = cor_o["duration_s"]
    with np.errstate(invalid="ignore", divide="ignore"):
        var_power = propagate(d["power_w"], cov) + (w_noise / np.where(dur > 0, dur, np.nan)) ** 2
    # noise: the slope noise of the smoothed curve at the peak over its curvature
    angle_noise = (_reps.peak_angle_noise_sd(seg, beta, cor_o["peak_smooth_nm"], pidx,
                                             cor_o["peak_window_n"], np.abs(gain[pidx]) * noise)
                   if k and noise > 0 and "peak_smooth_nm" in cor_o else np.zeros(k))
    var_angle = propagate(d["peak_angle_deg"], cov) + angle_noise ** 2 if k else np.zeros(0)
    sp, sw, spw = np.sqrt(var_peak), np.sqrt(var_work), np.sqrt(var_power)
    rows = {
        "rep": seg.movement_rep,
        "movement": np.arange(1, k + 1),
        "kind": seg.kind,
        "torque_direction": np.where(seg.direction > 0, "ccw", "cw"),
        "motion_direction": (np.where(seg.motion > 0, "ccw", np.where(seg.motion < 0, "cw",
                                                                       "still"))
                             if seg.motion is not None else np.full(k, "")),
        "phase": _majority_phases(seg),
        "mode": seg.mode if seg.mode is not None else np.full(k, ""),
        "speed_dps": seg.target_speed_dps,
        "measured_speed_dps": (seg.measured_speed_dps if seg.measured_speed_dps is not None
                               else seg.target_speed_dps),
        "programmed_speed_dps": (seg.programmed_speed_dps
                                 if seg.programmed_speed_dps is not None else np.zeros(k)),
        "start_s": t[seg.starts] if k else np.zeros(0),
        "end_s": t[seg.stops - 1] if k else np.zeros(0),
        # the peaks as vendor reports give them (the largest sample); the smoothed
        # estimator, which the bounds are built on, under its own name
        "peak_torque_raw_nm": raw_o["peak_max_nm"],
        "peak_torque_raw_max_nm": raw_o["peak_max_nm"],
        "peak_torque_raw_smoothed_nm": raw_o["peak_nm"],
        "peak_torque_nm": cor_o["peak_max_nm"],
        "peak_torque_smoothed_nm": cor_o["peak_nm"],
        "peak_torque_lo_nm": cor_o["peak_nm"] - z * sp,
        "peak_torque_hi_nm": cor_o["peak_nm"] + z * sp,
        "angle_of_peak_raw_deg": raw_o["peak_angle_deg"],
        "angle_of_peak_limb_deg": cor_o["peak_angle_deg"],
        "angle_of_peak_sd_deg": np.sqrt(var_angle),
        "work_raw_j": raw_o["work_j"],
        "work_j": cor_o["work_j"],
        "work_lo_j": cor_o["work_j"] - z * sw,
        "work_hi_j": cor_o["work_j"] + z * sw,
        "power_raw_w": raw_o["power_w"],
        "power_w": cor_o["power_w"],
        "power_lo_w": cor_o["power_w"] - z * spw,
        "power_hi_w": cor_o["power_w"] + z * spw,
        **{key: cor_o[key] for key in cor_o if key.startswith(("time_to_peak", "rfd_"))},
    }
    rows = {key: (np.broadcast_to(np.asarray(v), (k,)).copy() if np.ndim(v) == 0
                  else np.asarray(v)) for key, v in rows.items()}
    ratio_rows = []
    base = _reps.ratios(seg, cor_o["peak_nm"])
    raw_r = {(r_["speed_dps"], r_["cw_phase"], r_["ccw_phase"]): r_
             for r_ in _reps.ratios(seg, raw_o["peak_nm"])}
    for rr in base:
        i, j = rr["cw_index"], rr["ccw_index"]
        ratio = rr["ratio"]
        dr = [((po["peak_nm"][i] / po["peak_nm"][j]) - ratio) / h for po, h in zip(pert_o, hs)]
        # noise: relative errors of the two peaks add in quadrature
        rel = math.hypot(gain[pidx[i]] * noise / max(rr["cw_peak_nm"], 1e-12),
                         gain[pidx[j]] * noise / max(rr["ccw_peak_nm"], 1e-12))
        v = float(propagate([np.asarray(x) for x in dr], cov)) if dr else 0.0
        s = math.sqrt(v + (ratio * rel) ** 2)
        raw = raw_r.get((rr["speed_dps"], rr["cw_phase"], rr["ccw_phase"]),
                        {}).get("ratio", float("nan"))
        ratio_rows.append({"speed_dps": rr["speed_dps"], "ratio_cw_ccw_raw": raw,
                           "ratio_cw_ccw": ratio, "lo": ratio - z * s, "hi": ratio + z * s,
                           "cw_phase": rr["cw_phase"], "ccw_phase": rr["ccw_phase"]})
    return rows, ratio_rows


#: Integrated correlation length of the sensor noise for the noise part of the work bound
#: when none is measured, samples (5 ≈ noise filtered near fs/10); ``correct_session``
#: measures it from the data (:func:`isocorrect.correct.uncertainty.noise_correlation_samples`).
NOISE_CORRELATION_SAMPLES = 5.0


# -- one file ---------------------------------------------------------------------

def correct_file(path, settings: ApplySettings) -> CorrectionResult:
    """Read ``path`` and correct it with ``settings``.

    Raises
    ------
    InputError, ParameterError
        With one line naming the file.
    """
    session = load_session(path, columns=settings.columns, angle_frame=settings.angle_frame,
                           units=settings.units,
                           fallback_angle_frame=settings.calibration_angle_frame)
    model = settings.model_for(session)
    _, g_notes, g_warns = settings.gravity_for(session)
    g_warns = plausibility_warnings(model, settings.params, settings.sources) + g_warns
    res = correct_session(session, model, settings.uncertainty(model),
                          peak_smooth_s=settings.peak_smooth_s,
                          notes=list(settings.notes) + g_notes, warnings=g_warns,
                          include_personal=settings.include_personal)
    # what made these outputs, so that a batch can tell whether they are still current
    res.provenance["settings"] = settings.fingerprint()
    res.provenance["settings_sha256"] = settings.fingerprint_sha256()
    if settings.calibration_sha256:
        res.provenance["calibration_sha256"] = settings.calibration_sha256
    return res


# -- writing ------------------------------------------------------------------------

def output_names(samples_out: Path) -> tuple[Path, Path]:
    """The per-movement table's path beside the per-sample one (``<stem>_reps.csv``)."""
    samples_out = Path(samples_out)
    return samples_out, samples_out.with_name(samples_out.stem + "_reps.csv")


def _arrow_table(cols: dict[str, np.ndarray]):
    import pyarrow as pa

    from isocorrect.io.arrow import from_numpy

    arrays, names = [], []
    for k, v in cols.items():
        v = np.asarray(v)
        arrays.append(from_numpy(np.round(v, 6) if v.dtype.kind == "f" else v))
        names.append(k)
    return pa.Table.from_arrays(arrays, names=names)


def _write_csv_parallel(table, fh, min_rows: int = 200_000) -> None:
    """CSV of ``table`` into ``fh``: large tables are formatted in parts on several
    threads (pyarrow releases the GIL), then written in order; same bytes as one pass."""
    import io
    import os
    from concurrent.futures import ThreadPoolExecutor

    import pyarrow.csv as pcsv

    n = table.num_rows
    parts = min(os.cpu_count() or 1, 4, max(1, n // min_rows))
    if parts <= 1:
        pcsv.write_csv(table, fh, pcsv.WriteOptions(quoting_style="needed"))
        return
    bounds = np.linspace(0, n, parts + 1).astype(int)

    def fmt(i: int) -> bytes:
        buf = io.BytesIO()
        opts = pcsv.WriteOptions(quoting_style="needed", include_header=(i == 0))
        pcsv.write_csv(table.slice(bounds[i], bounds[i + 1] - bounds[i]), buf, opts)
        return buf.getvalue()

    with ThreadPoolExecutor(max_workers=parts - 1) as ex:
        later = [ex.submit(fmt, i) for i in range(1, parts)]
        opts = pcsv.WriteOptions(quoting_style="needed")
        pcsv.write_csv(table.slice(0, bounds[1]), fh, opts)
        for f in later:
            fh.write(f.result())


def write_columns(cols: dict[str, np.ndarray], path: Path, prov: dict[str, Any],
                  fmt: str | None = None) -> Path:
    """Write a column dict as CSV (pyarrow, provenance first line) or Parquet, atomically."""
    import json

    from isocorrect.io.write import PROVENANCE_PREFIX, atomic_write

    fmt = (fmt or ("parquet" if Path(path).suffix.lower() in (".parquet", ".pq") else "csv")).lower()
    table = _arrow_table(cols)
    if fmt == "csv":
        import pyarrow.csv as pcsv

        def writer(tmp: Path) -> None:
            with open(tmp, "wb") as fh:
                fh.write((PROVENANCE_PREFIX + json.dumps(prov, sort_keys=True,
                                                         default=str) + "\n").encode())
                _write_csv_parallel(table, fh)
    elif fmt == "parquet":
        import pyarrow.parquet as pq

        def writer(tmp: Path) -> None:
            meta = {b"isocorrect": json.dumps(prov, sort_keys=True, default=str).encode()}
            pq.write_table(table.replace_schema_metadata(meta), tmp)
    else:
        raise UsageError(f"unknown output format {fmt!r}: use csv or parquet")
    return atomic_write(path, writer)


def write_result(result: CorrectionResult, samples_out, fmt: str | None = None) -> list[Path]:
    """Write the per-sample table to ``samples_out`` and the per-movement table beside it.

    Returns
    -------
    list of Path
        The files written.
    """
    s_path, r_path = output_names(Path(samples_out))
    prov = dict(result.provenance)
    rep_cols = result.rep_columns
    prov_r = prov | {"table": "per-movement outcomes", "ratios": result.summary["ratios"]}
    write_columns(result.columns, s_path, prov | {"table": "per-sample"}, fmt)
    write_columns(rep_cols, r_path, prov_r, "csv")
    return [s_path, r_path]


__all__ = ["ApplySettings", "CorrectionResult", "correct_session", "correct_file",
           "load_session", "write_result", "write_columns", "output_names", "SAMPLE_COLUMNS",
           "READABLE_EXTENSIONS", "plausibility_warnings"]
