"""Figures: measured vs model and residual vs angle, per condition.

matplotlib is imported lazily with the non-interactive Agg backend, so
importing isocorrect never needs a display.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

DIRECTION_COLOURS = {"con": "tab:blue", "ecc": "tab:red", "iso": "tab:green",
                     "passive": "tab:gray", "moving": "tab:purple"}
MAX_PANELS = 12


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def conditions(run) -> list[tuple[float, float]]:
    """(speed °/s, torque level N·m) of every condition with active samples, sorted."""
    active = run.direction != "rest"
    speed = np.where(run.direction == "iso", 0.0, run.speed_dps)
    keys = np.column_stack([np.round(speed[active], 3), np.round(run.torque_level_nm[active], 3)])
    if keys.size == 0:
        return []
    uniq, counts = np.unique(keys, axis=0, return_counts=True)
    pairs = [(float(a), float(b)) for (a, b), c in zip(uniq, counts) if c >= 20]
    return sorted(pairs)[:MAX_PANELS]


def _grid(n: int):
    cols = min(n, 3)
    rows = int(math.ceil(n / cols)) if n else 1
    return rows, max(cols, 1)


def _cond_mask(run, speed, level):
    sp = np.where(run.direction == "iso", 0.0, run.speed_dps)
    return ((np.round(sp, 3) == speed) & (np.round(run.torque_level_nm, 3) == level)
            & (run.direction != "rest"))


def _label(speed, level):
    what = "isometric" if speed == 0 else f"{speed:g} °/s"
    return f"{what}, {level:g} N·m"


def _label_axes(ax, speed, level, ylabel: str) -> None:
    ax.set_title(_label(speed, level), fontsize=9)
    ax.set_xlabel("arm angle α (°)")
    ax.set_ylabel(ylabel)


def _finish(fig, axes, n_used: int, title: str):
    """Blank the unused panels, add legends and the title."""
    for ax in list(axes.flat)[n_used:]:
        ax.axis("off")
    for ax in list(axes.flat)[:n_used]:
        ax.legend(fontsize=7, markerscale=6, loc="best")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def measured_vs_model(run, predicted_nm, title: str):
    """Measured reading and model reading against angle, one panel per condition."""
    plt = _plt()
    conds = conditions(run)
    rows, cols = _grid(len(conds))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    a = run.alpha_deg
    for ax, (sp, lv) in zip(axes.flat, conds):
        m = _cond_mask(run, sp, lv)
        for d, colour in DIRECTION_COLOURS.items():
            k = m & (run.direction == d)
            if not k.any():
                continue
            ax.plot(a[k], run.reading_nm[k], ".", ms=1.5, color="0.6")
            ax.plot(a[k], predicted_nm[k], ".", ms=1.0, color=colour, label=f"model, {d}")
        _label_axes(ax, sp, lv, "torque reading (N·m)")
    return _finish(fig, axes, len(conds), f"{title}: measured (grey) and model")


def residual_vs_angle(run, residual_nm, noise_sd_nm: float, title: str):
    """Residual (model − measured) against angle, per condition, with the ±noise band."""
    plt = _plt()
    conds = conditions(run)
    rows, cols = _grid(len(conds))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False,
                             sharey=True)
    a = run.alpha_deg
    for ax, (sp, lv) in zip(axes.flat, conds):
        m = _cond_mask(run, sp, lv)
        ax.axhspan(-noise_sd_nm, noise_sd_nm, color="0.9", zorder=0)
        ax.axhline(0, color="0.4", lw=0.6)
        for d, colour in DIRECTION_COLOURS.items():
            k = m & (run.direction == d)
            if k.any():
                ax.plot(a[k], residual_nm[k], ".", ms=1.2, color=colour, label=d)
        _label_axes(ax, sp, lv, "model − measured (N·m)")
    return _finish(fig, axes, len(conds), f"{title}: residual (grey band: ±1 noise SD)")


def png_bytes(fig, dpi: int = 110) -> bytes:
    """The figure as PNG bytes (and close it)."""
    plt = _plt()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return buf.getvalue()


def save_png(data: bytes, path: str | Path) -> Path:
    """Write PNG bytes atomically."""
    from isocorrect.io.write import atomic_write

    return atomic_write(path, lambda tmp: tmp.write_bytes(data))


__all__ = ["measured_vs_model", "residual_vs_angle", "png_bytes", "save_png", "conditions"]
