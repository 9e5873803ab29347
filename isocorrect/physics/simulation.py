"""Virtual sessions: a built-in virtual ergometer.

The arm follows a prescribed motion (isometric holds, isokinetic sweeps with
smooth acceleration ramps, or passive sweeps); the subject produces a known
muscle torque; the model's forward map gives what the ergometer would report;
sensor noise (optionally low-pass filtered, as real exports are) is added.
The truth travels with the data (``reference_torque_nm``, ``limb_angle_deg``),
so any correction, calibration or diagnosis can be scored against it.

The ramps use a raised-cosine velocity profile: over a ramp of duration τ,
α̇ = ω (1 − cos(π t/τ)) / 2, so α̈ is continuous and finite and the ramp covers
ω τ / 2 of angle.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Sequence

import numpy as np

from isocorrect.errors import ParameterError
from isocorrect.physics.kinematics import Kinematics
from isocorrect.physics.model import Model
from isocorrect.units import DEG

PROTOCOLS = ("isometric", "isokinetic", "passive")

#: The most samples one simulated session may have (refused before any work beyond it).
MAX_SAMPLES = 10_000_000

#: Bytes a simulated sample takes, roughly: as CSV, and in memory while it is made.
CSV_BYTES_PER_SAMPLE = 110
MEMORY_BYTES_PER_SAMPLE = 400
PROFILES = ("constant", "physiological")
CONTRACTIONS = ("fixed", "concentric", "eccentric", "con-ecc")


@dataclass
class SimulationSpec:
    """What to simulate. Angles in degrees of the model frame, speeds in °/s.

    Attributes
    ----------
    protocol : {"isometric", "isokinetic", "passive"}
    range_deg : (float, float)
        Low and high arm angle (model frame; knee: −90 hanging, 0 extended).
    speeds_dps : list of float
        Isokinetic/passive speeds; one set per speed (and torque level).
    torques_nm : list of float
        Muscle torque levels, one set each (constant), or the peak (physiological).
    profile : {"constant", "physiological"}
        Constant torque, or a torque–angle bell peaking at ``peak_angle_deg``.
    contraction : {"fixed", "concentric", "eccentric", "con-ecc"}
        ``fixed``: torque keeps its given sign (so it is concentric one way and
        eccentric the other); ``concentric``/``eccentric``: the sign follows
        the motion (with/against); ``con-ecc``: two sets, one of each.
    reps : int
        Repetitions per set (isokinetic: one up-and-back movement each;
        isometric: holds per angle and torque level).
    fs_hz : float
        Sampling rate.
    noise_nm : float
        Standard deviation of the sensor noise as recorded, N·m.
    lowpass_hz : float or None
        Corner of a 2nd-order Butterworth filter applied to the noise (its SD
        is then rescaled to ``noise_nm``), mimicking filtered exports.
    seed : int
        Random seed; the same spec and seed give the same session.
    n_angles : int
        Isometric: number of hold angles over the range.
    hold_s, rise_s, rest_s : float
        Isometric plateau, torque rise/fall time and rest between holds; rest
        between isokinetic sets.
    lead_s : float
        Rest before the first movement or contraction, s: the arm still at the start of
        the range, no muscle torque (only the noise and what the model reads at rest), as
        a real session starts. 0 (the default) starts with the movement.
    ramp_s : float
        Isokinetic acceleration/deceleration time.
    pause_s : float
        Pause at each end of an isokinetic movement.
    peak_angle_deg : float or None
        Angle of peak torque for the physiological profile (default: 60 % of the
        way from the low to the high end of the range).
    """

    protocol: str = "isokinetic"
    range_deg: tuple[float, float] = (-90.0, 0.0)
    speeds_dps: list[float] = field(default_factory=lambda: [60.0])
    torques_nm: list[float] = field(default_factory=lambda: [50.0])
    profile: str = "constant"
    contraction: str = "fixed"
    reps: int = 3
    fs_hz: float = 100.0
    noise_nm: float = 0.0
    lowpass_hz: float | None = None
    seed: int = 0
    n_angles: int = 7
    hold_s: float = 2.0
    rise_s: float = 0.5
    rest_s: float = 0.5
    lead_s: float = 0.0
    ramp_s: float = 0.1
    pause_s: float = 0.1
    peak_angle_deg: float | None = None

    def check(self) -> "SimulationSpec":
        """Validate; raise :class:`ParameterError` with the offending option."""
        if self.protocol not in PROTOCOLS:
            raise ParameterError(f"protocol {self.protocol!r}: choose {', '.join(PROTOCOLS)}")
        if self.profile not in PROFILES:
            raise ParameterError(f"profile {self.profile!r}: choose {', '.join(PROFILES)}")
        if self.contraction not in CONTRACTIONS:
            raise ParameterError(
                f"contraction {self.contraction!r}: choose {', '.join(CONTRACTIONS)}")
        lo, hi = (float(x) for x in self.range_deg)
        if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
            raise ParameterError(f"range {lo:g}..{hi:g} deg: the high end must exceed the low end")
        if hi - lo > 360:
            raise ParameterError(f"range {lo:g}..{hi:g} deg is wider than a full turn")
        if self.protocol != "isometric":
            if not self.speeds_dps or any(not (s > 0 and math.isfinite(s)) for s in self.speeds_dps):
                raise ParameterError(f"speeds {self.speeds_dps}: each must be a positive number")
        if self.protocol != "passive":
            if not self.torques_nm or any(not math.isfinite(t) for t in self.torques_nm):
                raise ParameterError(f"torques {self.torques_nm}: give finite values in N·m")
        if not (self.fs_hz > 0 and math.isfinite(self.fs_hz)):
            raise ParameterError(f"fs {self.fs_hz}: the sampling rate must be positive")
        if self.reps < 1:
            raise ParameterError(f"reps {self.reps}: at least one repetition")
        if not (self.noise_nm >= 0):
            raise ParameterError(f"noise {self.noise_nm} N·m: must be zero or positive")
        if self.lowpass_hz is not None and not (0 < self.lowpass_hz < self.fs_hz / 2):
            raise ParameterError(
                f"low-pass {self.lowpass_hz} Hz must lie between 0 and half the sampling rate")
        if self.protocol == "isometric" and self.n_angles < 1:
            raise ParameterError("n_angles must be at least 1")
        for name in ("hold_s", "rise_s", "rest_s", "lead_s", "ramp_s", "pause_s"):
            if not getattr(self, name) >= 0:
                raise ParameterError(f"{name} = {getattr(self, name)}: must be zero or positive")
        self._check_size()
        return self

    def duration_s(self) -> float:
        """How long the session lasts, s (from the protocol's timing; within a few ramps)."""
        lo, hi = (float(x) for x in self.range_deg)
        if self.protocol == "isometric":
            return self.lead_s + self.n_angles * self._isometric_per_angle_s(lo, hi)
        levels = 1 if self.protocol == "passive" else len(self.torques_nm)
        modes = 2 if self.contraction == "con-ecc" else 1
        total = self.lead_s
        for speed in self.speeds_dps:
            per_rep = 2 * ((hi - lo) / speed + self.ramp_s + self.pause_s)
            total += levels * modes * (self.reps * per_rep + self.rest_s)
        return total

    def _isometric_per_angle_s(self, lo: float, hi: float) -> float:
        """Duration of one angle of the isometric protocol, s."""
        return ((hi - lo) / 30.0 + 0.2 + self.rest_s
                + len(self.torques_nm) * self.reps * (2 * self.rise_s + self.hold_s + self.rest_s))

    def n_samples(self) -> float:
        """About how many samples the session has (:meth:`duration_s` × ``fs_hz``)."""
        return self.duration_s() * self.fs_hz

    def _check_size(self) -> None:
        n = self.n_samples()
        if not n <= MAX_SAMPLES:
            raise ParameterError(
                f"the session would have about {n:.3g} samples ({self.duration_s():.3g} s at "
                f"{self.fs_hz:g} Hz): about {_gb(n * CSV_BYTES_PER_SAMPLE)} as CSV and "
                f"{_gb(n * MEMORY_BYTES_PER_SAMPLE)} of memory to make it; at most "
                f"{MAX_SAMPLES:,} samples: fewer repetitions, a lower sampling rate, or fewer "
                "speeds and torque levels", param="reps" if self.reps > 1000 else "fs_hz",
                value=self.reps if self.reps > 1000 else self.fs_hz)


def _gb(n_bytes: float) -> str:
    """``"3.2 GB"`` (MB below a gigabyte, TB from a terabyte)."""
    if n_bytes >= 1e12:
        return f"{n_bytes / 1e12:.3g} TB"
    return f"{n_bytes / 1e9:.3g} GB" if n_bytes >= 1e9 else f"{n_bytes / 1e6:.3g} MB"


# -- motion building blocks ------------------------------------------------

class _Track:
    """Accumulates samples of α(t) and the muscle torque, segment by segment."""

    def __init__(self, fs: float, alpha0_rad: float):
        self.dt = 1.0 / fs
        self.t0 = 0.0
        self.alpha = alpha0_rad
        self.parts: list[dict[str, np.ndarray]] = []

    def _times(self, duration: float) -> np.ndarray:
        n = max(int(round(duration / self.dt)), 1)
        return np.arange(n) * self.dt

    def hold(self, duration: float, torque=lambda t: 0.0 * t, **labels):
        if duration <= 0:
            return
        t = self._times(duration)
        self._add(t, np.full(t.size, self.alpha), np.zeros(t.size), np.zeros(t.size),
                  torque(t), labels)

    def move(self, target_rad: float, speed_rad_s: float, ramp_s: float, torque, **labels):
        """Go to ``target_rad`` at ``speed_rad_s`` with raised-cosine ramps.

        ``torque(alpha, alpha_dot)`` gives the muscle torque along the way.
        """
        delta = target_rad - self.alpha
        if delta == 0:
            return
        direction = math.copysign(1.0, delta)
        dist = abs(delta)
        w = speed_rad_s
        tau = min(ramp_s, dist / w)  # short moves: no cruise, shorter ramps
        cruise = max(dist / w - tau, 0.0)
        total = 2 * tau + cruise
        t = self._times(total)
        a, v, acc = _profile(t, w, tau, cruise)
        scale = dist / (w * (tau + cruise)) if (tau + cruise) > 0 else 1.0
        alpha = self.alpha + direction * a * scale
        vel = direction * v * scale
        accel = direction * acc * scale
        self._add(t, alpha, vel, accel, torque(alpha, vel), labels)
        self.alpha = target_rad

    def _add(self, t, alpha, vel, acc, torque, labels):
        n = t.size
        part = {"time_s": self.t0 + t, "alpha": alpha, "vel": vel, "acc": acc,
                "cm": np.broadcast_to(np.asarray(torque, float), (n,)).astype(float)}
        for k, val in labels.items():
            part[k] = np.full(n, val)
        self.parts.append(part)
        self.t0 += n * self.dt

    def collect(self, label_defaults: dict[str, Any]) -> dict[str, np.ndarray]:
        out: dict[str, list] = {}
        keys = ["time_s", "alpha", "vel", "acc", "cm", *label_defaults]
        for p in self.parts:
            n = p["time_s"].size
            for k in keys:
                out.setdefault(k, []).append(p[k] if k in p else np.full(n, label_defaults[k]))
        return {k: np.concatenate(v) for k, v in out.items()}


def _profile(t, w, tau, cruise):
    """Angle, velocity, acceleration of a ramp–cruise–ramp move of speed w."""
    a = np.empty_like(t)
    v = np.empty_like(t)
    acc = np.empty_like(t)
    t1, t2 = tau, tau + cruise
    up = t < t1
    mid = (t >= t1) & (t < t2)
    dn = t >= t2
    if tau > 0:
        x = t[up]
        v[up] = w * (1 - np.cos(np.pi * x / tau)) / 2
        acc[up] = w * np.pi / (2 * tau) * np.sin(np.pi * x / tau)
        a[up] = w / 2 * (x - tau / np.pi * np.sin(np.pi * x / tau))
    a_ramp = w * tau / 2
    x = t[mid] - t1
    v[mid] = w
    acc[mid] = 0.0
    a[mid] = a_ramp + w * x
    x = t[dn] - t2
    if tau > 0:
        v[dn] = w * (1 + np.cos(np.pi * x / tau)) / 2
        acc[dn] = -w * np.pi / (2 * tau) * np.sin(np.pi * x / tau)
        a[dn] = a_ramp + w * cruise + w / 2 * (x + tau / np.pi * np.sin(np.pi * x / tau))
    else:  # pragma: no cover - tau == 0 only for zero-length moves
        v[dn] = w
        acc[dn] = 0.0
        a[dn] = w * (cruise + x)
    return a, v, acc


def _bell(alpha_rad, lo, hi, peak):
    """Torque–angle shape in [0, 1]: a smooth bell, 1 at ``peak``, 0 at the range ends."""
    x = np.clip((alpha_rad - lo) / (hi - lo), 0.0, 1.0)
    p = (peak - lo) / (hi - lo)
    p = min(max(p, 0.05), 0.95)
    # map x so that the peak of sin(pi y) (y = 0.5) sits at x = p
    k = math.log(0.5) / math.log(p)
    y = x ** k
    return np.sin(np.pi * y) ** 1.2 * 0.9 + 0.1 * (1 - np.abs(2 * y - 1))


# -- the simulator -----------------------------------------------------------

def _isometric_protocol(track: "_Track", spec: SimulationSpec, lo: float, hi: float,
                        shape) -> None:
    """Holds at ``spec.n_angles`` angles, a contraction per torque level and repetition."""
    set_no = 0
    angles = np.linspace(lo, hi, spec.n_angles) if spec.n_angles > 1 else np.array([lo])
    rep = 0
    for ang in angles:
        track.move(float(ang), 30 * DEG, 0.2, lambda a, v: 0.0 * a)
        track.hold(spec.rest_s)
        for level in spec.torques_nm:
            set_no += 1
            for _ in range(spec.reps):
                rep += 1
                amp = level * float(shape(np.array([ang]))[0])
                rise = spec.rise_s

                def env(t, amp=amp, rise=rise, hold=spec.hold_s):
                    up = np.clip(t / rise, 0, 1) if rise > 0 else np.ones_like(t)
                    down = (np.clip((rise * 2 + hold - t) / rise, 0, 1) if rise > 0
                            else (t <= hold).astype(float))
                    return amp * 0.5 * (1 - np.cos(np.pi * np.minimum(up, down)))

                track.hold(2 * spec.rise_s + spec.hold_s, env, set=set_no, rep=rep,
                           torque_level_nm=level)
                track.hold(spec.rest_s)


def _moving_protocol(track: "_Track", spec: SimulationSpec, lo: float, hi: float,
                     shape) -> None:
    """Sweeps ``lo`` → ``hi`` → ``lo`` per speed, torque level, mode and repetition."""
    set_no = 0
    levels = [0.0] if spec.protocol == "passive" else list(spec.torques_nm)
    modes = ["concentric", "eccentric"] if spec.contraction == "con-ecc" else [spec.contraction]
    rep = 0
    for speed in spec.speeds_dps:
        w = speed * DEG
        for level in levels:
            for mode in modes:
                set_no += 1

                def torque(alpha, vel, level=level, mode=mode):
                    mag = level * shape(alpha)
                    if mode == "fixed":
                        return mag
                    sgn = np.sign(vel)
                    return np.abs(mag) * (sgn if mode == "concentric" else -sgn)

                for _ in range(spec.reps):
                    rep += 1
                    lab = dict(set=set_no, rep=rep, speed_dps=speed, torque_level_nm=level)
                    track.move(hi, w, spec.ramp_s, torque, **lab)
                    track.hold(spec.pause_s, lambda t, level=level: 0.0 * t, **lab)
                    track.move(lo, w, spec.ramp_s, torque, **lab)
                    track.hold(spec.pause_s, lambda t: 0.0 * t, **lab)
                track.hold(spec.rest_s)


def simulate_session(model: Model, spec: SimulationSpec):
    """Simulate a session.

    Parameters
    ----------
    model : Model
        The physics (effects and their parameter values) of the virtual ergometer.
    spec : SimulationSpec
        The protocol.

    Returns
    -------
    pandas.DataFrame
        Columns ``time_s, angle_deg, velocity_deg_s, acceleration_deg_s2,
        torque_nm, reference_torque_nm, limb_angle_deg, set, rep, phase,
        speed_dps, torque_level_nm``. ``df.attrs["isocorrect"]`` holds the
        parameters that made it.

    Raises
    ------
    ParameterError
        For a bad spec or model parameters.
    """
    import pandas as pd

    spec.check()
    lo, hi = (float(x) * DEG for x in spec.range_deg)
    track = _Track(spec.fs_hz, lo)
    peak = (spec.peak_angle_deg * DEG if spec.peak_angle_deg is not None
            else lo + 0.6 * (hi - lo))
    defaults = {"set": 0, "rep": 0, "speed_dps": 0.0, "torque_level_nm": 0.0}

    def shape(alpha):
        if spec.profile == "constant":
            return np.ones_like(np.asarray(alpha, float))
        return _bell(np.asarray(alpha, float), lo, hi, peak)

    track.hold(spec.lead_s)  # the arm at rest before the first movement
    if spec.protocol == "isometric":
        _isometric_protocol(track, spec, lo, hi, shape)
    else:
        _moving_protocol(track, spec, lo, hi, shape)
    d = track.collect(defaults)
    kin = Kinematics(d["alpha"], d["vel"], d["acc"], d["time_s"])
    cm = d["cm"]
    reading = model.forward(kin, cm)
    noise = _noise(len(kin), spec)
    beta = model.geometry(kin.alpha_rad).beta_rad
    phase = _phase(cm, d["vel"])
    df = pd.DataFrame({
        "time_s": np.round(d["time_s"], 9),
        "angle_deg": d["alpha"] / DEG,
        "velocity_deg_s": d["vel"] / DEG,
        "acceleration_deg_s2": d["acc"] / DEG,
        "torque_nm": reading + noise,
        "reference_torque_nm": cm,
        "limb_angle_deg": beta / DEG,
        "set": d["set"].astype(int),
        "rep": d["rep"].astype(int),
        "phase": phase,
        "speed_dps": d["speed_dps"].astype(float),
        "torque_level_nm": d["torque_level_nm"].astype(float),
    })
    df.attrs["isocorrect"] = {"simulation": spec_record(spec), "model": model.describe()}
    return df


def spec_record(spec: SimulationSpec) -> dict[str, Any]:
    """JSON-friendly form of a spec."""
    rec = asdict(spec)
    rec["range_deg"] = list(spec.range_deg)
    return rec


def _phase(cm: np.ndarray, vel: np.ndarray) -> np.ndarray:
    """con / ecc / iso / passive / rest per sample, from C_m and α̇."""
    active = np.abs(cm) > 1e-9
    moving = np.abs(vel) > 1e-9
    power = cm * vel
    out = np.full(cm.size, "rest", dtype=object)
    out[moving & ~active] = "passive"
    out[active & ~moving] = "iso"
    out[active & moving & (power > 0)] = "con"
    out[active & moving & (power < 0)] = "ecc"
    return out.astype(str)


def _noise(n: int, spec: SimulationSpec) -> np.ndarray:
    if spec.noise_nm == 0:
        return np.zeros(n)
    rng = np.random.default_rng(spec.seed)
    e = rng.standard_normal(n + 2000)
    if spec.lowpass_hz:
        from scipy.signal import butter, lfilter

        b, a = butter(2, spec.lowpass_hz / (spec.fs_hz / 2))
        e = lfilter(b, a, e)
    e = e[2000:]  # let the filter settle
    return e / np.std(e) * spec.noise_nm


def simulate(effects: str | Sequence[str] = "offset", *, params: dict[str, Any] | None = None,
             **spec_kwargs: Any):
    """One-call form: ``simulate("offset+strap", params={"E": 0.1}, protocol="isokinetic")``.

    Returns the DataFrame of :func:`simulate_session`.
    """
    return simulate_session(Model(effects, **(params or {})), SimulationSpec(**spec_kwargs))
