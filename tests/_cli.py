"""Calling the command line in-process from tests."""

from isocorrect.cli.main import main


def run(args, capsys):
    """Run ``isocorrect ARGS``; return (exit code, stdout, stderr)."""
    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    out, err = capsys.readouterr()
    return code, out, err


def short_run(tmp_path, n=12):
    """A plain table of ``n`` samples, too short to estimate its sensor noise from (a warning
    names the noise SD); returns its path."""
    import numpy as np

    p = tmp_path / "short.csv"
    t = np.arange(n) / 100.0
    angle = np.linspace(-90.0, -80.0, n)
    torque = 50.0 * np.sin(np.linspace(0.2, 3.0, n)) + 2.0
    p.write_text("time_s,angle_deg,velocity_deg_s,torque_nm\n" + "".join(
        f"{a:.4f},{b:.4f},60,{c:.4f}\n" for a, b, c in zip(t, angle, torque)))
    return p
