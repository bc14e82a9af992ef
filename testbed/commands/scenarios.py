"""CLI commands: ``testbed scenarios list | validate | show | import | schema`` (registered by :func:`register`).

Every command that reads suites takes YAML suite files and OpenSCENARIO files (``*.xosc``: a scenario or a
parameter distribution; :mod:`envs.openscenario`); ``--ego NAME`` names the ego entity of the latter."""

from __future__ import annotations

import json
from pathlib import Path

import typer
import yaml
from rich.console import Console
from rich.table import Table

from envs.errors import InputError

scenarios_app = typer.Typer(
    name="scenarios",
    help=(
        "Inspect scenario suites: list expanded ids, validate files, print one expanded scenario.\n\n"
        "Example:\n\n"
        "  testbed scenarios list scenarios/\n\n"
        "  testbed scenarios validate scenarios/ccr.yaml my-suite.yaml\n\n"
        "  testbed scenarios show scenarios/ccr.yaml ccrb-50kmh-12m-6ms2\n\n"
        "  testbed scenarios import NCAP_AEB_C2C_CCRb_Variation_2023.xosc --out ccrb.yaml"
    ),
    no_args_is_help=True,
)

PATHS_HELP = "Suite files (YAML, or OpenSCENARIO *.xosc) or directories of them (catalogs left out)."
EGO_HELP = "OpenSCENARIO files: the entity that is the ego (default: the one named Ego, any case)."


@scenarios_app.command("list")
def list_(
    paths: list[Path] = typer.Argument(..., help=PATHS_HELP),
    family: str | None = typer.Option(None, "--family", "-f", help="Only scenarios of this family, e.g. ccrs."),
    ids_only: bool = typer.Option(False, "--ids", help="Print bare ids, one per line (for scripts)."),
    ego: str | None = typer.Option(None, "--ego", help=EGO_HELP),
) -> None:
    """List the expanded scenarios of suites as a table.

    Example: testbed scenarios list scenarios/ --family cut-in
    """
    from envs.suite import load_suites  # highway-env loads with the suite checks: not for `testbed --help`

    suites = load_suites(paths, ego)
    rows = [(s, sc) for s in suites for sc in s.scenarios if family is None or sc.family == family]
    if ids_only:
        for _, sc in rows:
            typer.echo(sc.id)
        return
    table = Table(title=f"{len(rows)} scenarios in {len(suites)} suites")
    for col in ("suite", "id", "family", "road", "ego km/h", "actors", "s", "trials", "baseline"):
        table.add_column(col, justify="right" if col in ("ego km/h", "actors", "s", "trials") else "left",
                         no_wrap=col == "id")
    for s, sc in rows:
        table.add_row(s.suite, sc.id, sc.family, sc.road.kind, f"{sc.ego.speed_kmh:g}",
                      str(len(sc.actors) + sc.traffic.count), f"{sc.duration_s:g}", str(sc.trials),
                      sc.expect.baseline)
    console = Console()
    if not console.is_terminal:  # a pipe or a CI log: do not squeeze the table into 80 columns
        console = Console(width=160)
    console.print(table)


@scenarios_app.command("validate")
def validate(paths: list[Path] = typer.Argument(..., help=PATHS_HELP),
             ego: str | None = typer.Option(None, "--ego", help=EGO_HELP),
             recursive: bool = typer.Option(False, "--recursive", "-r",
                                            help="Directories: their folders below too (catalogs left out).")) -> None:
    """Validate suite files: print one line per file, errors as FILE: FIELD: REASON; exit 2 on any error. With
    several files a last line counts them.

    Examples: testbed scenarios validate scenarios/ ·
    testbed scenarios validate -r OSC-NCAP-scenarios/OpenSCENARIO/NCAP   (Euro NCAP's own files: which map)
    """
    from envs.suite import load_suite, suite_files  # highway-env loads with the suite checks: not for --help

    files = suite_files(paths, recursive)
    failed = scenarios = 0
    for f in files:
        try:
            suite = load_suite(f, ego)
        except InputError as err:
            failed += 1
            typer.echo(f"error: {err}", err=True)
        else:
            scenarios += len(suite.scenarios)
            typer.echo(f"ok {f}: suite {suite.suite}, {len(suite.scenarios)} scenarios")
    if len(files) > 1:
        typer.echo(f"{len(files) - failed} of {len(files)} files ok ({scenarios} scenarios), {failed} refused")
    if failed:
        # SystemExit, not typer.Exit: testbed.cli.main runs click with standalone_mode=False, which returns a
        # typer.Exit code from app() where main() drops it
        raise SystemExit(2)


@scenarios_app.command("show")
def show(
    path: Path = typer.Argument(..., help="A suite file."),
    scenario_id: str = typer.Argument(..., help="Expanded scenario id (see `testbed scenarios list`)."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of YAML."),
    ego: str | None = typer.Option(None, "--ego", help=EGO_HELP),
) -> None:
    """Print one expanded scenario with every default filled in, and its content hash.

    Example: testbed scenarios show scenarios/ccr.yaml ccrs-50kmh-lat0m
    """
    from envs.suite import load_suite  # highway-env loads with the suite checks: not for `testbed --help`

    scenario = load_suite(path, ego).get(scenario_id)
    data = {"content_hash": scenario.content_hash(), **scenario.model_dump(mode="json")}
    if as_json:
        typer.echo(json.dumps(data, indent=2))
    else:
        typer.echo(yaml.safe_dump(data, sort_keys=False, allow_unicode=True), nl=False)


@scenarios_app.command("import")
def import_(
    path: Path = typer.Argument(..., help="An OpenSCENARIO file (*.xosc): a scenario or a ParameterValueDistribution."),
    out: Path | None = typer.Option(None, "--out", "-o", help="Write the YAML suite here instead of stdout."),
    ego: str | None = typer.Option(None, "--ego", help=EGO_HELP),
) -> None:
    """Write the YAML suite equivalent to an OpenSCENARIO file; running it gives the same results.json entries
    (scenario_hash included) as running the .xosc itself.

    Example: testbed scenarios import NCAP_AEB_C2C_CCRb_Variation_2023.xosc --out ccrb.yaml
    """
    from envs.openscenario import is_openscenario, openscenario_yaml  # the importer and highway-env: not for --help
    from envs.suite import load_suite, parse_suite

    if not is_openscenario(path):
        raise InputError("expected an OpenSCENARIO file (*.xosc)", file=str(path))
    text = openscenario_yaml(path, ego)
    direct = load_suite(path, ego)
    again = parse_suite(yaml.safe_load(text), str(out or path), out or path)
    if [s.content_hash() for s in again.scenarios] != [s.content_hash() for s in direct.scenarios]:
        raise RuntimeError("the YAML suite does not reload into the imported scenarios")  # a bug, not bad input
    if out is None:
        typer.echo(text, nl=False)
    else:
        out.write_text(text, encoding="utf-8")
        typer.echo(f"wrote {out}: suite {direct.suite}, {len(direct.scenarios)} scenarios")


@scenarios_app.command("schema")
def schema(out: Path | None = typer.Option(None, "--out", "-o", help="Write here instead of stdout.")) -> None:
    """Print the JSON Schema of suite files (generated from the models).

    Example: testbed scenarios schema --out scenarios/schema.json
    """
    text = schema_text()
    if out is None:
        typer.echo(text, nl=False)
    else:
        out.write_text(text, encoding="utf-8")
        typer.echo(f"wrote {out}")


def schema_text() -> str:
    """The published schema file's exact text."""
    from envs.suite import suite_json_schema  # highway-env loads with the suite module: not for `testbed --help`

    return json.dumps(suite_json_schema(), indent=2, ensure_ascii=False) + "\n"


def register(app: typer.Typer) -> None:
    """Add this module's commands to the ``testbed`` app."""
    app.add_typer(scenarios_app, name="scenarios")
