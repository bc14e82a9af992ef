"""The ``testbed`` command line.

Each command group lives in its own module under :mod:`testbed.commands` and registers itself on the app.
User errors (:class:`envs.errors.InputError`) print one line to stderr and exit with code 2, no traceback.
"""

from __future__ import annotations

import sys

import typer

from envs.errors import InputError
from testbed.commands import dataset, demo, knowledge, modelcmd, render, run, scenarios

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

for module in (scenarios, render, run, modelcmd, dataset, demo, knowledge):
    module.register(app)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    try:
        # Non-standalone click returns the command's exit code (typer.Exit included) instead of exiting.
        rc = app(args=argv, standalone_mode=False)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except typer.Exit as exit_:
        return exit_.exit_code
    except (typer.Abort, KeyboardInterrupt):
        print("aborted", file=sys.stderr)
        return 130
    except Exception as err:  # click usage errors come through here in non-standalone mode
        import click

        if isinstance(err, click.ClickException):
            err.show()
            return 2
        raise
    return rc if isinstance(rc, int) else 0


if __name__ == "__main__":
    sys.exit(main())
