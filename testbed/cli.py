"""The ``testbed`` command line.

Each command group lives in its own module under :mod:`testbed.commands` and registers itself on the app.
User errors print one line to stderr and exit with code 2, no traceback: bad input
(:class:`envs.errors.InputError`), usage errors of the command line itself (an unknown option or command, a value
of the wrong type, a missing argument; the framework's message, with its "Did you mean" hint), and a path that
names a file where a folder must go or the reverse.
"""

from __future__ import annotations

import sys

import typer

try:  # typer >= 0.24 vendors click as typer._click and raises its exceptions, not click's
    from typer._click.exceptions import ClickException, NoArgsIsHelpError
except ImportError:  # pragma: no cover - an older typer on the real click
    from click.exceptions import ClickException, NoArgsIsHelpError  # type: ignore[assignment]  # the same classes

from envs.errors import InputError
from testbed.commands import dataset, demo, knowledge, modelcmd, policycmd, render, run, scenarios, search

USAGE_EXIT = 2
"""Exit code of usage and input errors."""

PATH_KIND_ERRORS = {
    FileExistsError: "exists and is not a folder",
    NotADirectoryError: "a part of this path is a file, not a folder",
    IsADirectoryError: "is a folder, not a file",
}
"""OS errors of a path that names the wrong kind of thing (``--out README.md`` for a folder), as reasons."""

app = typer.Typer(
    name="testbed",
    help=(
        "The Anticipation Testbed: closed-loop tests of accident-anticipation models and the braking "
        "interventions they trigger, on scripted near-crash scenarios in highway-env.\n\n"
        "Typical session:\n\n"
        "  testbed scenarios list scenarios/          # what can be run\n\n"
        "  testbed run scenarios/ccr.yaml --policy ttc-aeb --out out/ref\n\n"
        "  testbed compare out/ref/results.json out/new/results.json\n\n"
        "Exit codes: 0 all passed, 1 failures or regressions, 2 usage or input errors."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)

for module in (scenarios, render, run, search, modelcmd, policycmd, dataset, demo, knowledge):
    module.register(app)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    try:
        # Non-standalone click returns the command's exit code (typer.Exit included) instead of exiting.
        rc = app(args=argv, prog_name="testbed", standalone_mode=False)
    except InputError as err:
        return usage_error(str(err))
    except typer.Exit as exit_:
        return exit_.exit_code
    except (typer.Abort, KeyboardInterrupt):
        print("aborted", file=sys.stderr)
        return 130
    except NoArgsIsHelpError as err:  # a group without its command: the help is the message
        if err.format_message().strip():  # (rich help is printed to stdout when it is built)
            err.show()
        return USAGE_EXIT
    except ClickException as err:  # usage errors come through here in non-standalone mode
        command = getattr(getattr(err, "ctx", None), "command_path", None)
        return usage_error(f"{command}: {err.format_message()}" if command else err.format_message())
    except tuple(PATH_KIND_ERRORS) as err:
        if err.filename is None:
            raise
        return usage_error(str(InputError(PATH_KIND_ERRORS[type(err)], file=str(err.filename))))
    return rc if isinstance(rc, int) else 0


def usage_error(message: str) -> int:
    """Print ``error: MESSAGE`` as one line on stderr; the exit code of a usage error."""
    print(f"error: {' '.join(message.split())}", file=sys.stderr)
    return USAGE_EXIT


if __name__ == "__main__":
    sys.exit(main())
