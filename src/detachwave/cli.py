"""The `detachwave` command line. Each area registers its own commands (``register(app)``) from a
small module of its own, so this file stays a table of contents.

Conventions (tests/test_cli_conventions.py): a usage error (unknown command or option, missing
argument, bad value, option without its value) prints the usage line and one error line and exits
with code 2; so does bad input (:class:`~detachwave.errors.UserInputError`, with a traceback under
``--debug``); ``--version`` prints ``detachwave <version>``. Output folders follow
:mod:`detachwave.outdir`.
"""
from __future__ import annotations

import importlib
import sys
from typing import Optional

import typer

PROG = "detachwave"

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="detachwave: simulate and measure detachment waves in elastomer sliding.")

# modules that define `register(app: typer.Typer) -> None`
COMMAND_MODULES = (
    "detachwave.run.commands",        # run, demo, config show, bench, verify
    "detachwave.analysis.commands",   # analyze, compare
    "detachwave.video.commands",      # video, hertz
    "detachwave.sweep.commands",      # sweep, report
    "detachwave.sweep.converge",      # converge
    "detachwave.sweep.reproduce",     # reproduce
    "detachwave.sound.commands",      # sound
)

_DEBUG = False


def version() -> str:
    """The installed distribution's version (importlib.metadata), else ``detachwave.__version__``."""
    from importlib import metadata
    try:
        return metadata.version(PROG)
    except metadata.PackageNotFoundError:
        from detachwave._version import __version__
        return __version__


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"{PROG} {version()}")
        raise typer.Exit(0)


@app.callback()
def _root(debug: bool = typer.Option(False, "--debug", help="Show tracebacks for errors."),
          show_version: Optional[bool] = typer.Option(None, "--version", callback=_print_version,
                                                      is_eager=True, help="Print the version and exit.")
          ) -> None:
    global _DEBUG
    _DEBUG = debug


_REGISTERED = False


def _register_all() -> None:
    global _REGISTERED
    if _REGISTERED:           # main() may be called many times in one process (the tests)
        return
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(app)
    _REGISTERED = True


# --- exceptions of whichever click the installed typer uses -------------------------------------
# typer < 0.22 raises click's own exceptions (typer.Exit is click.exceptions.Exit); recent typer
# vendors click as typer._click and raises its copies, which click's classes do not match. Both
# families are looked up when present, and anything that quacks like a click exception (.show()
# and an integer .exit_code) is handled the same way.

def _classes(name: str) -> tuple[type, ...]:
    found = []
    for module_name in ("typer._click.exceptions", "typer.exceptions", "click.exceptions"):
        try:
            module = importlib.import_module(module_name)
        except ImportError:
            continue
        cls = getattr(module, name, None)
        if isinstance(cls, type) and cls not in found:
            found.append(cls)
    return tuple(found)


def _is_click_like(err: BaseException) -> bool:
    return callable(getattr(err, "show", None)) and isinstance(getattr(err, "exit_code", None), int)


def _is_usage_error(err: BaseException) -> bool:
    if isinstance(err, _classes("UsageError")):
        return True
    # duck typing: an unknown click copy's UsageError family (exit code 2 and the usage context)
    return _is_click_like(err) and any(c.__name__ == "UsageError" for c in type(err).__mro__)


def _exit_code(err: BaseException) -> Optional[int]:
    """The code of a typer/click Exit (any copy), else None."""
    if isinstance(err, (typer.Exit, *_classes("Exit"))):
        return int(getattr(err, "exit_code", 0) or 0)
    return None


def _show_usage_error(err: BaseException) -> None:
    if type(err).__name__ == "NoArgsIsHelpError":
        if getattr(err, "format_message", None) and err.format_message().strip():
            err.show()          # the help text (typer's rich help prints itself instead)
        return
    err.show()                  # "Usage: ...", "Try '... --help' for help.", "Error: ..."


def main(argv: list[str] | None = None) -> int:
    """Console entry point: usage errors and bad input give one paragraph and exit code 2
    (a traceback with --debug for bad input)."""
    global _DEBUG
    from detachwave.errors import UserInputError

    _DEBUG = False                  # set by the root callback; main() may run many times in a process
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    _register_all()
    if not [a for a in argv if a != "--debug"]:
        # no command: the help, and exit code 2 as click >= 8.2 does (click 8.1 gave 0)
        argv, no_command = ["--help"], True
    else:
        no_command = False
    try:
        rc = app(argv, prog_name=PROG, standalone_mode=False)   # typer.Exit(n) comes back as n
        if no_command:
            return 2
    except UserInputError as err:
        if _DEBUG or debug:
            import traceback
            traceback.print_exc()
        else:
            typer.echo(f"error: {err}", err=True)
        return 2
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        return 130
    except Exception as err:
        code = _exit_code(err)
        if code is not None:
            return 2 if no_command else code
        if _is_usage_error(err):
            _show_usage_error(err)
            return 2
        if isinstance(err, _classes("Abort")):
            typer.echo("aborted", err=True)
            return 130
        if _is_click_like(err) and not (_DEBUG or debug):     # another click error (e.g. FileError)
            err.show()
            return err.exit_code or 1
        raise
    return rc if isinstance(rc, int) else 0


if __name__ == "__main__":
    sys.exit(main())
