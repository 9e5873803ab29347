"""Draw synthetic side photos of a dynamometer set-up from a known geometry.

``python tools/make_photo_sample.py`` writes the bundled sample
(``sample_data/photo/``: two knee photos, at rest and at effort, and their
points file). The tests import :func:`draw_photo` to make photos of random
set-ups. Each marker is drawn in its own pure colour (axis blue, pad green,
joint centre red, level reference magenta) so a test can find it again.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

MARKER_RGB = {"axis": (0, 0, 255), "pad": (0, 200, 0), "joint": (255, 0, 0),
              "level1": (255, 0, 255), "level2": (255, 0, 255)}


def image_points(*, E: float, phi_deg: float, alpha_deg: float, arm_px: float,
                 axis_px=(400.0, 300.0), side: str = "right", roll_deg: float = 0.0,
                 level_y_px: float | None = None,
                 joint: str = "knee") -> dict[str, tuple[float, float]]:
    """Image coordinates (x right, y down) of the axis, pad, joint centre and level points.

    The model frame (x the way the subject faces, y up) is drawn mirrored for
    ``side = "left"`` and turned by the camera's roll ``roll_deg`` (counter-clockwise
    on the image).
    """
    s = 1.0 if side == "right" else -1.0
    r = math.radians(roll_deg)
    ax = np.asarray(axis_px, float)

    def img(vx, vy):  # model-frame vector → image point
        x, y = s * vx, vy  # mirrored, still y up
        x, y = x * math.cos(r) - y * math.sin(r), x * math.sin(r) + y * math.cos(r)
        return tuple(ax + np.array([x, -y]))

    a, p = math.radians(alpha_deg), math.radians(phi_deg)
    out = {"axis": tuple(ax), "pad": img(arm_px * math.cos(a), arm_px * math.sin(a)),
           "joint": img(E * arm_px * math.cos(p), E * arm_px * math.sin(p))}
    ly = -(level_y_px if level_y_px is not None else 0.7 * arm_px)
    jx, jy = E * arm_px * math.cos(p), E * arm_px * math.sin(p)
    prox = (0.0, 0.9) if joint in ("ankle", "elbow") else (-0.9, 0.05)  # segment above the joint
    out["proximal"] = img(jx + prox[0] * arm_px, jy + prox[1] * arm_px)
    out["level1"] = img(-0.9 * arm_px, ly)
    out["level2"] = img(0.9 * arm_px, ly)
    return out


def draw_photo(path, pts: dict, size=(800, 600), joint: str = "knee") -> Path:
    """Draw the set-up with these image points and save a PNG of exactly ``size`` pixels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Polygon

    w, h = size
    fig = plt.figure(figsize=(w / 100, h / 100), dpi=100)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.axis("off")
    ax.add_patch(Polygon([(0, 0), (w, 0), (w, h), (0, h)], color="#e8e4dc"))
    A, P, J = (np.asarray(pts[k]) for k in ("axis", "pad", "joint"))
    L1, L2 = np.asarray(pts["level1"]), np.asarray(pts["level2"])
    ax.plot(*zip(L1, L2), color="#8a7f70", lw=6, solid_capstyle="butt")  # the floor line
    u = (P - A) / np.linalg.norm(P - A)
    ax.add_patch(Circle(tuple(A), 55, color="#555b66"))  # the dynamometer head
    ax.add_patch(Circle(tuple(A), 22, color="#9aa0aa"))
    ax.plot(*zip(np.asarray(pts["proximal"]), J), color="#c9a98c", lw=38, solid_capstyle="round")  # thigh / shank
    ax.plot(*zip(J, J + (P - A) * 1.05), color="#d8b89c", lw=30, solid_capstyle="round")
    ax.plot(*zip(A, P), color="#30343a", lw=14, solid_capstyle="round")  # the arm
    ax.add_patch(Polygon(_pad_corners(P, u), color="#1f3f6f"))  # the pad
    for key, rad in (("axis", 5), ("pad", 5), ("joint", 5), ("level1", 4), ("level2", 4)):
        rgb = tuple(c / 255 for c in MARKER_RGB[key])
        ax.add_patch(Circle(tuple(pts[key]), rad, color=rgb, antialiased=False, zorder=5))
    ax.text(12, h - 14, f"synthetic {joint} set-up (isocorrect sample)", fontsize=10,
            color="#555")
    path = Path(path)
    fig.savefig(path, dpi=100, metadata={"Software": None})
    plt.close(fig)
    return path


def _pad_corners(P, u, half_len=22.0, half_w=34.0):
    n = np.array([-u[1], u[0]])
    return [tuple(P + a * u * half_len + b * n * half_w) for a, b in ((-1, -1), (1, -1), (1, 1),
                                                                       (-1, 1))]


def find_markers(path) -> dict[str, tuple[float, float]]:
    """Centroids of the pure-colour markers in a photo drawn by :func:`draw_photo`."""
    import matplotlib.image as mpimg

    img = (mpimg.imread(str(path))[:, :, :3] * 255).round().astype(int)
    out = {}
    for key in ("axis", "pad", "joint"):
        mask = np.all(np.abs(img - np.array(MARKER_RGB[key])) <= 2, axis=2)
        ys, xs = np.nonzero(mask)
        if xs.size:
            out[key] = (float(xs.mean() + 0.5), float(ys.mean() + 0.5))
    mask = np.all(np.abs(img - np.array(MARKER_RGB["level1"])) <= 2, axis=2)
    ys, xs = np.nonzero(mask)
    if xs.size:
        left = xs < xs.mean()
        out["level1"] = (float(xs[left].mean() + 0.5), float(ys[left].mean() + 0.5))
        out["level2"] = (float(xs[~left].mean() + 0.5), float(ys[~left].mean() + 0.5))
    return out


SAMPLE = {  # the bundled knee set-up: l_e = 40 cm drawn 300 px long (0.75 px per mm)
    "arm_length_cm": 40.0, "arm_px": 300.0,
    "photos": [
        {"name": "knee_rest.png", "condition": "rest", "E": 0.03, "phi_deg": 150.0,
         "alpha_deg": -80.0},
        {"name": "knee_effort.png", "condition": "effort", "E": 0.09, "phi_deg": 110.0,
         "alpha_deg": -30.0},
    ],
}


def main(out_dir: str = "sample_data/photo") -> None:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# isocorrect points file: the bundled synthetic knee photos (tools/make_photo_sample.py).",
             "# Image coordinates in pixels, x right, y down; the points as drawn.",
             'joint = "knee"', 'side = "right"', 'unit = "px"',
             f"arm_length_cm = {SAMPLE['arm_length_cm']}", "image_width = 800",
             "image_height = 600", "precision = 1.0"]
    for ph in SAMPLE["photos"]:
        pts = image_points(E=ph["E"], phi_deg=ph["phi_deg"], alpha_deg=ph["alpha_deg"],
                           arm_px=SAMPLE["arm_px"], axis_px=(330.0, 260.0))
        draw_photo(out / ph["name"], pts)
        lines += ["", "[[photo]]", f'name = "{ph["name"]}"', f'condition = "{ph["condition"]}"',
                  f"alpha_deg = {ph['alpha_deg']}"]
        for key, name in (("axis", "axis"), ("pad", "pad"), ("joint", "joint_centre")):
            x, y = pts[key]
            lines.append(f"{name} = [{x:.2f}, {y:.2f}]")
    (out / "knee_points.toml").write_text("\n".join(lines) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main(*sys.argv[1:])
