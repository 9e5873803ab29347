"""``isocorrect calibrate-photo``: write the page to click the points on a photo; and the
``estimate-offset --method points`` branch that reads the points file it saves."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import List, Optional

import typer

from isocorrect.cli.common import command_class, handle_errors, message

HELP = (
    "Write one self-contained HTML page (no network; the photos embedded) to calibrate the "
    "offset from a side photo of the set-up: click the dynamometer axis, the pad and the joint "
    "centre, drag to refine, read E, φ and d with 95 % bounds, and save the calibration file "
    "'isocorrect apply --calibration' reads (and the points file 'isocorrect estimate-offset "
    "--method points' reads). See docs/photo-calibration.md. Exit codes: 0 ok; 1 bad input; "
    "2 usage error."
)
PAGE_NAME = "photo-calibration.html"


def register(app: typer.Typer) -> None:
    app.command("calibrate-photo", help=HELP, cls=command_class())(calibrate_photo)


@handle_errors
def calibrate_photo(
    photos: List[Path] = typer.Argument(..., help="Photos of the set-up (PNG, JPEG, GIF, WebP)."),
    arm_length_cm: float = typer.Option(..., "--arm-length-cm",
                                        help="Axis-to-pad distance l_e, cm (the photo's scale)."),
    out: Path = typer.Option(..., "--out", "-o", help="Folder to write the page into."),
    joint: str = typer.Option("knee", help="knee | ankle | elbow | shoulder (landmark help)."),
    side: str = typer.Option("right", help="right: lateral photo of a right limb (the subject "
                             "faces the image's right); left: of a left limb (mirrored)."),
    precision_px: Optional[float] = typer.Option(
        None, "--precision-px", help="Click precision, px (1 SD of each coordinate); default "
        "2 px per 1000 px of image."),
    level: bool = typer.Option(False, "--level", help="Ask for a level reference (two points "
                               "on a horizontal line) on each photo."),
    alpha_deg: Optional[List[float]] = typer.Option(
        None, "--alpha-deg", help="Arm angle of each photo, model frame, deg (repeat, in the "
        "order of the photos)."),
    condition: Optional[List[str]] = typer.Option(
        None, "--condition", help="rest | effort for each photo (repeat; one value for all)."),
) -> None:
    from isocorrect import __version__
    from isocorrect.calibrate.photo_page import build_page
    from isocorrect.errors import InputError, UsageError
    from isocorrect.io.inputs import check_regular
    from isocorrect.io.privacy import public_file_name
    from isocorrect.io.atomic import check_output_folder, output_set
    from isocorrect.io.write import atomic_write

    if not (math.isfinite(arm_length_cm) and arm_length_cm > 0):
        raise UsageError(f"--arm-length-cm {arm_length_cm:g}: must be a positive length")
    if precision_px is not None and not (math.isfinite(precision_px) and precision_px > 0):
        raise UsageError(f"--precision-px {precision_px:g}: must be positive")
    joint, side = joint.lower(), side.lower()
    if joint not in ("knee", "ankle", "elbow", "shoulder"):
        raise UsageError(f"--joint {joint}: use knee, ankle, elbow or shoulder")
    if side not in ("right", "left"):
        raise UsageError(f"--side {side}: use right or left")
    alphas = list(alpha_deg or [])
    if alphas and len(alphas) != len(photos):
        raise UsageError(f"--alpha-deg given {len(alphas)} times for {len(photos)} photos")
    conds = [c.lower() for c in (condition or [])]
    if len(conds) == 1:
        conds = conds * len(photos)
    if conds and (len(conds) != len(photos) or any(c not in ("rest", "effort") for c in conds)):
        raise UsageError("--condition: rest or effort, once for all photos or once per photo")
    check_output_folder(out)
    items = []
    for p in photos:
        if not os.path.lexists(p):
            raise InputError("photo not found", path=p)
        check_regular(p)  # a FIFO or device is refused before it is opened (never blocks)
        try:
            data = p.read_bytes()
        except FileNotFoundError:
            raise InputError("photo not found", path=p) from None
        except OSError as exc:
            raise InputError(f"cannot read photo: {exc.strerror}", path=p) from None
        items.append((public_file_name(p.name), data))
    try:
        html = build_page(items, arm_length_cm=arm_length_cm, joint=joint, side=side,
                          precision_px=precision_px, level=level, alpha_deg=alphas,
                          conditions=conds, version=__version__)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    target = out / PAGE_NAME
    with output_set(out):
        atomic_write(target, lambda tmp: tmp.write_text(html, encoding="utf-8"))
    typer.echo(str(target))
    message(f"wrote {target}: open it in a browser, click the points, save the calibration; "
            "then: isocorrect apply SESSION --calibration calibration.json")
