"""The self-contained page where the user clicks the axis, the pad and the joint centre.

:func:`build_page` fills ``page.html`` with the formula (``points.js``, the
same as :mod:`isocorrect.calibrate.points`), the interaction (``page.js``),
the landmark help and the photos as data URLs: one HTML file that needs no
network. :mod:`.pointsfile` reads the points file the page saves.
"""

from __future__ import annotations

import base64
import hashlib
import json
from importlib import resources
from typing import Any, Sequence

from isocorrect.calibrate.points import FILE_METHOD, JOINTS, SIDES

#: Image types the page embeds, by their first bytes.
IMAGE_MAGIC = {b"\x89PNG\r\n\x1a\n": "image/png", b"\xff\xd8\xff": "image/jpeg",
               b"GIF8": "image/gif", b"RIFF": "image/webp"}

POINT_HELP = {
    "axis": {"title": "the dynamometer axis",
             "text": "the centre of the dynamometer's shaft, the point its arm turns about "
                     "(the centre of the shaft cap or hub)."},
    "pad": {"title": "the pad",
            "text": "the point on the arm the arm length l_e is measured to (the centre of the "
                    "pad or strap); l_e sets the scale of the photo."},
    "joint": {"title": "the joint centre",
              "text": "the joint's rotation centre, marked from the landmark below."},
    "level1": {"title": "a level reference",
               "text": "two points on a line that is horizontal in the room (the seat's edge, a "
                       "floor line, a spirit level on the chair), when the camera was not level."},
    "level2": {"title": "the level reference's second point", "text": ""},
}

_SVG = ('<svg class="diagram" viewBox="0 0 300 170" role="img" aria-label="{label}">'
        '<title>{label}</title>{body}'
        '<circle cx="{ax}" cy="{ay}" r="9" fill="none" stroke="#06c" stroke-width="3"/>'
        '<text x="{ax}" y="{aty}" font-size="11" fill="#06c" text-anchor="middle">axis</text>'
        '<circle cx="{jx}" cy="{jy}" r="5" fill="#d00"/>'
        '<text x="{jtx}" y="{jty}" font-size="11" fill="#d00">{jname}</text>'
        '<rect x="{px}" y="{py}" width="16" height="10" fill="#0a0" transform="rotate({pr} {px} {py})"/>'
        '<text x="{ptx}" y="{pty}" font-size="11" fill="#0a0">pad</text></svg>')


def _limb(points: str) -> str:
    return f'<polyline points="{points}" fill="none" stroke="#555" stroke-width="14" ' \
           'stroke-linecap="round" stroke-linejoin="round"/>'


JOINT_HELP = {
    "knee": {"landmark": "knee: the lateral femoral epicondyle (the bony bump on the outside of "
                         "the knee, palpate it and put a sticker on it before the photo).",
             "svg": _SVG.format(label="knee, lateral view", body=_limb("20,60 150,70 230,150"),
                                ax=150, ay=62, aty=45, jx=152, jy=72, jtx=160, jty=98,
                                jname="lateral epicondyle", px=215, py=128, pr=45, ptx=240,
                                pty=140)},
    "ankle": {"landmark": "ankle: the tip of the lateral malleolus (the outer ankle bone); the "
                          "pad is the point of the foot plate l_e is measured to.",
              "svg": _SVG.format(label="ankle, lateral view", body=_limb("120,10 125,120 250,125"),
                                 ax=128, ay=134, aty=160, jx=126, jy=118, jtx=136, jty=108,
                                 jname="lateral malleolus", px=225, py=112, pr=0, ptx=228,
                                 pty=105)},
    "elbow": {"landmark": "elbow: the lateral epicondyle of the humerus (the bony point on the "
                          "outside of the elbow), the forearm's rotation centre in flexion.",
              "svg": _SVG.format(label="elbow, lateral view", body=_limb("110,10 112,110 250,110"),
                                 ax=112, ay=122, aty=150, jx=114, jy=108, jtx=124, jty=98,
                                 jname="lateral epicondyle", px=228, py=98, pr=0, ptx=228,
                                 pty=92)},
    "shoulder": {"landmark": "shoulder (flexion/extension, side view): the centre of the humeral "
                             "head, about 3–5 cm below the lateral tip of the acromion; mark the "
                             "acromion and estimate down from it (the least precise landmark: "
                             "set the click precision accordingly).",
                 "svg": _SVG.format(label="shoulder, lateral view",
                                    body=_limb("60,160 80,30 120,40 200,130"),
                                    ax=112, ay=52, aty=25, jx=116, jy=58, jtx=128, jty=66,
                                    jname="humeral head", px=185, py=108, pr=48, ptx=205,
                                    pty=120)},
}


def image_data_url(data: bytes, name: str = "photo") -> str:
    """A ``data:`` URL of a PNG, JPEG, GIF or WebP image.

    Raises
    ------
    ValueError
        Not one of these image types (by its first bytes).
    """
    mime = next((m for magic, m in IMAGE_MAGIC.items() if data.startswith(magic)), None)
    if mime is None:
        raise ValueError(f"{name}: not a PNG, JPEG, GIF or WebP image")
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def build_page(photos: Sequence[tuple[str, bytes]], *, arm_length_cm: float,
               joint: str = "knee", side: str = "right", precision_px: float | None = None,
               level: bool = False, alpha_deg: Sequence[float | None] = (),
               conditions: Sequence[str] = (), version: str = "") -> str:
    """The page's HTML text, every resource inlined.

    Parameters
    ----------
    photos : sequence of (name, bytes)
        The photos (name as shown and recorded, image bytes).
    arm_length_cm : float
        l_e the page starts with.
    joint, side : str
        Starting choices (``knee``/``ankle``/``elbow``/``shoulder``; ``right``/``left``).
    precision_px : float, optional
        Click precision (1 SD, px); None: from each image's size.
    level : bool
        Ask for a level reference on each photo.
    alpha_deg : sequence of float or None
        Known arm angle per photo (model frame), or None.
    conditions : sequence of str
        ``rest``/``effort`` per photo (default rest).
    version : str
        Tool version recorded in the saved files.

    Returns
    -------
    str

    Raises
    ------
    ValueError
        An unknown joint or side, or a file that is not an image.
    """
    if joint not in JOINTS or side not in SIDES:
        raise ValueError(f"joint {joint!r} / side {side!r}: expected {JOINTS} / {SIDES}")
    config: dict[str, Any] = {
        "photos": [{"name": name, "data_url": image_data_url(data, name),
                    "sha256": hashlib.sha256(data).hexdigest(),
                    "alpha_deg": alpha_deg[k] if k < len(alpha_deg) else None,
                    "condition": conditions[k] if k < len(conditions) else "rest"}
                   for k, (name, data) in enumerate(photos)],
        "arm_length_cm": arm_length_cm, "joint": joint, "side": side,
        "precision_px": precision_px, "level": level, "version": version,
        "method": FILE_METHOD, "help": {"points": POINT_HELP, "joints": JOINT_HELP},
    }
    here = resources.files(__name__)
    html = (here / "page.html").read_text(encoding="utf-8")
    parts = {"/*POINTS_JS*/": (here / "points.js").read_text(encoding="utf-8"),
             "/*PAGE_JS*/": (here / "page.js").read_text(encoding="utf-8"),
             "/*CONFIG*/": json.dumps(config).replace("</", "<\\/")}
    for key, text in parts.items():
        html = html.replace(key, text.replace("</script", "<\\/script"), 1)
    return html
