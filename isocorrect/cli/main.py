"""``isocorrect``: the command-line entry point."""

from __future__ import annotations

import importlib
import importlib.util

import typer

from isocorrect import __version__
from isocorrect.cli.common import STATE

app = typer.Typer(
    name="isocorrect",
    help=("Correct isokinetic and isometric dynamometer torque for joint-axis offset, "
          "gravity, inertia, strap and friction; calibrate the offset; simulate sessions; "
          "find which effect a model is missing."),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain help: fast start-up, clean in pipes
    context_settings={"help_option_names": ["-h", "--help"]},
)

#: Command modules, in the order ``--help`` lists them. Each has ``register(app)``.
COMMAND_MODULES = (
    "inspect_cmd",
    "apply_cmd",
    "estimate_offset_cmd",
    "compare_cmd",
    "diagnose_cmd",
    "simulate_cmd",
    "effects_cmd",
    "report_cmd",
    "summarize_cmd",
    "progress_cmd",
    "calibrate_photo_cmd",
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"isocorrect {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    debug: bool = typer.Option(False, "--debug", help="Show full tracebacks on errors."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Only errors on stderr."),
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                 help="Print the version and exit."),
) -> None:
    STATE["debug"] = debug
    STATE["quiet"] = quiet


for _name in COMMAND_MODULES:
    _full = f"isocorrect.cli.{_name}"
    if importlib.util.find_spec(_full) is not None:
        importlib.import_module(_full).register(app)


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point.

    Usage errors (unknown option, a value of the wrong type) print one line on
    stderr and exit 2, like every other isocorrect error.
    """
    import sys

    from isocorrect.cli.common import guard_streams
    from isocorrect.errors import IsocorrectError

    click_error = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")
    args = list(sys.argv[1:] if argv is None else argv)
    STATE["argv"] = args
    restore = guard_streams(args)
    try:
        rv = _run(argv, click_error)
        sys.stdout.flush()  # a stdout that cannot take the last lines fails here, in one line
    except Exception as exc:  # with --debug: the traceback, through the guarded stderr
        if isinstance(exc, IsocorrectError) and not STATE["debug"]:
            sys.stderr.write(f"error: {exc}\n")  # outside a command (--version, full disk)
        else:
            import traceback

            traceback.print_exc()
        rv = getattr(exc, "exit_code", 1)
    finally:
        restore()
    sys.exit(rv)


def _run(argv, click_error) -> int:
    import sys

    try:
        rv = app(args=argv, prog_name="isocorrect", standalone_mode=False)
    except click_error as exc:
        ctx = getattr(exc, "ctx", None)
        hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
        text = exc.format_message().strip()
        if text:
            sys.stderr.write(f"error: {text}{hint}\n")
        return exc.exit_code
    except typer.Abort:
        sys.stderr.write("aborted\n")
        return 1
    except BrokenPipeError:  # stdout closed by its reader (help piped into head)
        from isocorrect.cli.common import quiet_broken_pipe

        quiet_broken_pipe()
        return 0
    return rv if isinstance(rv, int) else 0
