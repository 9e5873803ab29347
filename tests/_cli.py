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
