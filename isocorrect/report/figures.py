"""Figures of a session report: PNG images as data URLs, drawn with matplotlib.

- :func:`curve_figure`: torque against angle for each repetition of one torque
  direction, raw (dashed) and corrected with its band;
- :func:`time_figure`: the whole session against time, raw and corrected.

Angles are the joint's clinical angle where the angle frame names the joint (knee
flexion: 0 = full extension, flexion positive, whatever the vendor counts), else the
file's own frame; raw torque is drawn against the arm angle, corrected torque against
the limb angle. Torque is drawn as its magnitude in the movement's direction, so both
directions read upwards; a line is broken where the torque changes sign from one
sample to the next (an unsigned export signed by the motion flips at each reversal:
no vertical jump is drawn there). See docs/commands/report.md.
"""

from __future__ import annotations

import base64
import io
from typing import Any

import numpy as np

from isocorrect.io.frames import direction_words, joint_angle_deg, joint_angle_label

#: Panels per row in a per-repetition grid.
PANELS_PER_ROW = 5
#: Resolution of the images (dots per inch): sharp in print at their size.
DPI = 130

RAW_COLOR = "#7a7a7a"
CORRECTED_COLOR = "#1f5fa8"
BAND_COLOR = "#9cc0e8"


def pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def png_data_url(fig) -> str:
    """A matplotlib figure as a ``data:image/png;base64,...`` URL (the figure is closed).

    Parameters
    ----------
    fig : matplotlib.figure.Figure

    Returns
    -------
    str
    """
    plt = pyplot()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _movement_rows(samples, movement: int, frame_name: str | None) -> dict[str, np.ndarray]:
    sel = samples["movement"].to_numpy() == movement
    cols = ("angle_file_deg", "limb_angle_file_deg", "torque_raw_nm", "torque_corrected_nm",
            "torque_lo_nm", "torque_hi_nm", "phase")
    m = {c: samples[c].to_numpy()[sel] for c in cols}
    if joint_angle_label(frame_name) is not None:  # the joint's one convention
        m["angle_file_deg"] = joint_angle_deg(frame_name, samples["angle_deg"].to_numpy()[sel])
        m["limb_angle_file_deg"] = joint_angle_deg(frame_name,
                                                   samples["limb_angle_deg"].to_numpy()[sel])
    return m


def broken_at_sign_flips(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A line's points with a gap (NaN) wherever ``y`` changes sign between two samples.

    An unsigned export signed by the direction of motion jumps from +|C| to −|C| at each
    reversal; drawn joined, that is a vertical line the torque never made.

    Parameters
    ----------
    x, y : ndarray

    Returns
    -------
    (x, y) : ndarray, with one NaN point between the samples of each flip
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    flip = np.flatnonzero(np.sign(y[1:]) * np.sign(y[:-1]) < 0) + 1
    return np.insert(x, flip, np.nan), np.insert(y, flip, np.nan)


def _draw_movement(ax, m: dict[str, np.ndarray], sign: float) -> None:
    active = m["phase"] != "rest"
    keep = active if active.sum() >= 2 else np.ones_like(active)
    lo, hi = sign * m["torque_lo_nm"][keep], sign * m["torque_hi_nm"][keep]
    beta = m["limb_angle_file_deg"][keep]
    order = np.argsort(beta, kind="stable")
    if np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)):
        ax.fill_between(beta[order], np.minimum(lo, hi)[order], np.maximum(lo, hi)[order],
                        color=BAND_COLOR, alpha=0.6, linewidth=0, label="95 % band")
    ax.plot(*broken_at_sign_flips(m["angle_file_deg"][keep], sign * m["torque_raw_nm"][keep]),
            "--", color=RAW_COLOR, linewidth=1.0, label="raw")
    ax.plot(*broken_at_sign_flips(beta, sign * m["torque_corrected_nm"][keep]), "-",
            color=CORRECTED_COLOR, linewidth=1.4, label="corrected")


def _angle_label(frame_name: str | None) -> str:
    """The angle axis's words: the joint's clinical angle, else the file's frame."""
    joint = joint_angle_label(frame_name)
    return f"{joint.split(' (')[0]}, °" if joint else "angle (file frame), °"


def curve_figure(samples, reps, direction: str, title: str, level: float = 0.95,
                 frame_name: str | None = None) -> str:
    """Torque–angle curves of one torque direction, one panel per repetition.

    Parameters
    ----------
    samples : pandas.DataFrame
        ``CorrectionResult.samples``.
    reps : pandas.DataFrame
        ``CorrectionResult.reps``.
    direction : str
        ``cw`` or ``ccw``.
    title : str
        Figure title (e.g. "Extensors (ccw)").
    level : float
        Coverage of the band (for the legend).
    frame_name : str, optional
        The session's angle frame: a frame that names the joint gives the joint's
        clinical angle on the axis (:func:`isocorrect.io.frames.joint_angle_deg`).

    Returns
    -------
    str
        A PNG data URL; "" when the file has no movement in that direction.
    """
    plt = pyplot()
    rows = reps[reps["torque_direction"].astype(str) == direction]
    if len(rows) == 0:
        return ""
    n = len(rows)
    ncol = min(n, PANELS_PER_ROW)
    nrow = int(np.ceil(n / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(11.0, 2.5 * nrow + 0.6), sharey=True,
                             squeeze=False)
    sign = -1.0 if direction == "cw" else 1.0
    for ax, (_, r) in zip(axes.flat, rows.iterrows()):
        _draw_movement(ax, _movement_rows(samples, int(r["movement"]), frame_name), sign)
        after = " · after the set" if str(r.get("after_set", "")).lower() in ("true", "1") else ""
        ax.set_title(f"rep {int(r['rep'])} · {r['phase']} · {float(r['speed_dps']):.0f} °/s"
                     f"{after}", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, linewidth=0.3, alpha=0.6)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax in axes[:, 0]:
        ax.set_ylabel("torque, N·m", fontsize=8)
    for ax in axes[-1, :]:
        ax.set_xlabel(_angle_label(frame_name), fontsize=8)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    labels = [f"{level:.0%} band" if lab == "95 % band" else lab for lab in labels]
    fig.legend(handles, labels, loc="upper right", fontsize=8, ncol=3, frameon=False,
               bbox_to_anchor=(1.0, 1.0))
    fig.suptitle(title, x=0.01, y=0.995, ha="left", va="top", fontsize=10, fontweight="bold")
    fig.tight_layout()  # leaves the suptitle's height free at the top, where the legend sits
    return png_data_url(fig)


def time_figure(samples, frame_name: str | None = None) -> str:
    """The whole session against time: raw and corrected torque, and the arm angle.

    Parameters
    ----------
    samples : pandas.DataFrame

    Returns
    -------
    str
        A PNG data URL.
    """
    plt = pyplot()
    t = samples["time_s"].to_numpy()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(11.0, 3.4), sharex=True,
                                 gridspec_kw={"height_ratios": (2.2, 1.0)})
    a1.plot(*broken_at_sign_flips(t, samples["torque_raw_nm"].to_numpy()), color=RAW_COLOR,
            linewidth=0.7, label="raw")
    a1.plot(*broken_at_sign_flips(t, samples["torque_corrected_nm"].to_numpy()),
            color=CORRECTED_COLOR, linewidth=0.8, label="corrected")
    a1.set_ylabel("torque, N·m", fontsize=8)
    a1.legend(fontsize=8, frameon=False, ncol=2, loc="upper right")
    joint = joint_angle_label(frame_name) is not None
    angle = (joint_angle_deg(frame_name, samples["angle_deg"].to_numpy()) if joint
             else samples["angle_file_deg"].to_numpy())
    a2.plot(t, angle, color="#444444", linewidth=0.8)
    a2.set_ylabel(_angle_label(frame_name).replace(", °", " (arm), °"), fontsize=8)
    a2.set_xlabel("time, s", fontsize=8)
    for ax in (a1, a2):
        ax.tick_params(labelsize=7)
        ax.grid(True, linewidth=0.3, alpha=0.6)
    fig.tight_layout()
    return png_data_url(fig)


def session_figures(samples, reps, joint: str | None, level: float = 0.95,
                    frame_name: str | None = None) -> list[dict[str, Any]]:
    """Every figure of a report: the session against time, then one per direction.

    Parameters
    ----------
    samples, reps : pandas.DataFrame
    joint : str or None
        The session's joint (``knee`` names the muscle groups).
    level : float
    frame_name : str, optional
        The angle frame: its anatomical words name each direction's figure.

    Returns
    -------
    list of dict
        ``id``, ``title``, ``src`` (a data URL), ``alt``.
    """
    words = direction_words(frame_name)
    if joint == "knee":
        names = {"ccw": "Extensors (extension torque)", "cw": "Flexors (flexion torque)"}
    elif words != ("ccw", "cw"):
        names = {"ccw": f"{words[0].capitalize()} torque", "cw": f"{words[1].capitalize()} torque"}
    else:
        names = {"ccw": "Counter-clockwise torque", "cw": "Clockwise torque"}
    out = [{"id": "fig-time", "title": "The session", "src": time_figure(samples, frame_name),
            "alt": "raw and corrected torque and the arm angle against time"}]
    for d in ("ccw", "cw"):
        src = curve_figure(samples, reps, d, names[d], level, frame_name)
        if src:
            out.append({"id": f"fig-{d}", "title": names[d], "src": src,
                        "alt": f"{names[d]}: torque against angle per repetition, raw and "
                               f"corrected with the {level:.0%} band"})
    return out


__all__ = ["curve_figure", "time_figure", "session_figures", "png_data_url",
           "broken_at_sign_flips"]
