"""The `detachwave` command line. Each area registers its own commands (``register(app)``) from a
small module of its own, so this file stays a table of contents."""
from __future__ import annotations

import importlib
import sys

import typer

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="detachwave: simulate and measure detachment waves in elastomer sliding.")

# modules that define `register(app: typer.Typer) -> None`
COMMAND_MODULES = (
    "detachwave.run.commands",        # run, demo, config show, bench, verify
    "detachwave.analysis.commands",   # analyze
    "detachwave.video.commands",      # video, hertz
    "detachwave.sweep.commands",      # sweep, report
)

_DEBUG = False


@app.callback()
def _root(debug: bool = typer.Option(False, "--debug", help="Show tracebacks for errors.")) -> None:
    global _DEBUG
    _DEBUG = debug


def _register_all() -> None:
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as err:
            if err.name == name:      # the area has no commands yet
                continue
            raise
        module.register(app)


def main(argv: list[str] | None = None) -> int:
    """Console entry point: user errors give one paragraph and exit code 2 (traceback with --debug)."""
    from detachwave.errors import UserInputError

    _register_all()
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        rc = app(argv, standalone_mode=False)      # typer.Exit(n) comes back as n here
    except UserInputError as err:
        if _DEBUG or "--debug" in argv:
            raise
        typer.echo(f"error: {err}", err=True)
        return 2
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        return 130
    except typer.Exit as ex:
        return ex.exit_code
    except Exception as err:  # click usage errors
        import click
        if isinstance(err, click.exceptions.ClickException):
            err.show()
            return 2
        if isinstance(err, click.exceptions.Abort):
            return 130
        raise
    return rc if isinstance(rc, int) else 0


if __name__ == "__main__":
    sys.exit(main())
