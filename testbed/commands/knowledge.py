"""CLI commands: ``reports``, ``textbank``, ``alerts`` and ``archive`` (registered by :func:`register`)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from envs.errors import InputError

reports_app = typer.Typer(help="Accident / non-accident report corpora (paper Step 2).", no_args_is_help=True)
textbank_app = typer.Typer(help="Text banks: class embeddings of a report corpus.", no_args_is_help=True)
alerts_app = typer.Typer(help="Alerts: the legality rule base (paper Step 4).", no_args_is_help=True)
archive_app = typer.Typer(help="The SQLite accident archive (paper post-step).", no_args_is_help=True)

DEFAULT_BANK_CACHE = Path(os.environ.get("TESTBED_CACHE", Path.home() / ".cache" / "anticipation-testbed")) / "textbanks"
TABLE1_WIDTH = 124  # the Table-1 layout needs this many columns; narrower consoles would truncate the labels
CORPUS_HELP = ("Corpus files or folders: .jsonl reports, the paper's accident.json / non_accident.json, "
               "DMV-style records (.csv or .json), or archives (.sqlite).")
ARCHIVE_SUFFIXES = (".sqlite", ".sqlite3", ".db")


def _load_reports(paths: list[Path]) -> list:
    """Reports of corpus files and folders, and of archives (``.sqlite``), in the order given."""
    from model.reports.importers import read_corpus  # loaded when the command runs: `testbed --help` stays light
    from testbed.archive.db import Archive

    reports: list = []
    for path in paths:
        if path.suffix.lower() in ARCHIVE_SUFFIXES:
            if not path.is_file():
                raise InputError("no such archive", file=str(path))
            with Archive(path) as archive:
                reports.extend(archive.reports())
        else:
            reports.extend(read_corpus([path]))
    return reports


@reports_app.command("stats")
def reports_stats(
    corpus: list[Path] = typer.Argument(..., help=CORPUS_HELP, show_default=False),
    json_out: Path = typer.Option(None, "--json", help="Also write the table as JSON here."),
) -> None:
    """Severity by contributing factor, in the layout of the paper's Table 1.

    Counts every accident report that has a severity; multi-valued fields (a movement per party) count once per
    value.

    Example:

      testbed reports stats data/dmv_records.csv out/run/archive_reports.jsonl
    """
    from model.reports.schema import SEVERITIES  # loaded when the command runs: `testbed --help` stays light
    from model.reports.stats import severity_table

    table = severity_table(_load_reports(corpus))
    out = Table(title=f"Severity by factor ({table.n_reports} accident reports, {table.n_skipped} not counted)",
                title_justify="left")
    out.add_column("Factor")
    out.add_column("Value")
    for s in SEVERITIES:
        out.add_column(s.capitalize(), justify="right")
        out.add_column("%", justify="right")
    out.add_column("Total", justify="right")
    for factor, rows in table.to_dict()["factors"].items():
        for i, row in enumerate(rows):
            cells = [f"{row['counts'][s]}" for s in SEVERITIES]
            pcts = [f"{row['percent'][s]:.2f}%" for s in SEVERITIES]
            out.add_row(factor if i == 0 else "", row["label"], *[x for pair in zip(cells, pcts) for x in pair],
                        str(row["total"]), end_section=i == len(rows) - 1)
    Console(width=max(Console().width, TABLE1_WIDTH)).print(out)
    if json_out is not None:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        json_out.write_text(json.dumps(table.to_dict(), indent=1, sort_keys=True) + "\n")


@reports_app.command("import")
def reports_import(
    sources: list[Path] = typer.Argument(..., help=CORPUS_HELP, show_default=False),
    out: Path = typer.Option(..., "--out", "-o", help="Corpus to write (.jsonl).", show_default=False),
) -> None:
    """Normalise corpora into one JSON-lines corpus of typed reports.

    Example:

      testbed reports import paper/accident.json paper/non_accident.json dmv.csv --out corpus.jsonl
    """
    from model.reports.importers import write_corpus  # loaded when the command runs: `testbed --help` stays light

    reports = _load_reports(sources)
    write_corpus(reports, out)
    kinds = {k: sum(r.kind == k for r in reports) for k in ("accident", "non_accident")}
    Console(stderr=True).print(f"wrote {len(reports)} reports ({kinds['accident']} accident, "
                               f"{kinds['non_accident']} non-accident) to {out}")


@textbank_app.command("build")
def textbank_build(
    corpus: list[Path] = typer.Argument(None, help=CORPUS_HELP, show_default=False),
    out: Path = typer.Option(..., "--out", "-o", help="Text bank to write (.npz).", show_default=False),
    encoder: str = typer.Option("minilm", "--encoder", help="Text encoder: minilm | openclip:ARCH[:PRETRAINED] | "
                                "longclip:[ARCH:]FILE."),
    per_type: bool = typer.Option(False, "--per-type",
                                  help="Add one class per collision type (accident:rear_end, ...)."),
    from_archive: list[Path] = typer.Option(None, "--from-archive", help="Also take the reports of this archive "
                                            "(repeatable): the paper's self-improving loop."),
    include_predicted: bool = typer.Option(False, "--include-predicted", help="Keep predicted accidents (warnings; "
                                           "may be false alarms) in the accident class."),
    cache_dir: Path = typer.Option(DEFAULT_BANK_CACHE, "--cache-dir", help="Cache of banks by content hash."),
    no_cache: bool = typer.Option(False, "--no-cache", help="Always encode, never read or write the cache."),
) -> None:
    """Encode a corpus into the class embeddings of the model's text branch (row 0 non_accident, row 1 accident).

    Examples:

      testbed textbank build corpus.jsonl --out banks/dmv.npz

      testbed textbank build corpus.jsonl --from-archive out/run/archive.sqlite --per-type --out banks/grown.npz

      testbed train --dataset sim:data/sim --text-bank banks/grown.npz --out out/grown.safetensors
    """
    from model.reports.classes import text_classes  # loaded when the command runs: `testbed --help` stays light
    from model.textbank import build_text_bank

    for db in from_archive or []:
        if db.suffix.lower() not in ARCHIVE_SUFFIXES:
            raise InputError(f"not an archive (expected {', '.join(ARCHIVE_SUFFIXES)})", file=str(db))
    if not corpus and not from_archive:
        raise InputError("give a corpus, --from-archive, or both", file="textbank build")
    reports = _load_reports(list(corpus or []) + list(from_archive or []))
    classes = text_classes(reports, per_type=per_type, include_predicted=include_predicted)
    console = Console(stderr=True)
    with console.status(f"encoding {sum(map(len, classes.values()))} narratives with {encoder}"):
        bank = build_text_bank(classes, encoder=encoder, cache_dir=None if no_cache else cache_dir)
    bank.save(out)
    table = Table(title=f"{out}  ({bank.encoder}, {bank.dim}-d, hash {bank.content_hash[:12]})", title_justify="left")
    table.add_column("row", justify="right")
    table.add_column("class")
    table.add_column("narratives", justify="right")
    for i, name in enumerate(bank.class_names):
        table.add_row(str(i), name, str(len(classes[name])))
    Console().print(table)


@alerts_app.command("rules")
def alerts_rules(
    rules: Path = typer.Option(None, "--rules", help="Rule base YAML (default: the bundled rules.yaml)."),
) -> None:
    """Validate and show a legality rule base.

    Example:

      testbed alerts rules --rules my_rules.yaml
    """
    from testbed.alerts.legality import RuleBase  # loaded when the command runs: `testbed --help` stays light

    base = RuleBase.load(rules)
    table = Table(title=f"{base.name}: {len(base.rules)} rules, default limit {base.speed_limit_ms:.1f} m/s",
                  title_justify="left")
    for col in ("rule", "actions", "check", "on violation", "text"):
        table.add_column(col)
    for r in base.rules:
        table.add_row(r.id, ", ".join(r.actions), r.check, f"replace: {r.replace}" if r.replace else "drop", r.text)
    Console().print(table)


def _counts_table(title: str, counts: dict) -> Table:
    table = Table(title=title, title_justify="left")
    table.add_column("value")
    table.add_column("count", justify="right")
    for k, n in counts.items():
        table.add_row(str(k), str(n))
    return table


@archive_app.command("stats")
def archive_stats(
    db: Path = typer.Argument(..., help="Archive file.", show_default=False),
    json_out: bool = typer.Option(False, "--json", help="Print JSON instead of tables."),
) -> None:
    """Episodes by outcome and reports by origin, collision type and severity.

    Example:

      testbed archive stats out/run/archive.sqlite
    """
    from testbed.archive.db import Archive  # loaded when the command runs: `testbed --help` stays light

    if not db.is_file():
        raise InputError("no such archive", file=str(db))
    with Archive(db) as archive:
        stats = archive.stats()
    if json_out:
        typer.echo(json.dumps(stats, indent=1, sort_keys=True))
        return
    console = Console()
    console.print(f"{db}: schema v{stats['schema_version']}, {stats['episodes']} episodes, {stats['reports']} reports, "
                  f"{stats['duplicates_skipped']} repeated episodes skipped")
    for key, title in (("outcomes", "episodes by outcome"), ("origins", "reports by origin"),
                       ("collision_types", "accident reports by collision type"),
                       ("severities", "accident reports by severity")):
        console.print(_counts_table(title, stats[key]))


@archive_app.command("export")
def archive_export(
    db: Path = typer.Argument(..., help="Archive file.", show_default=False),
    out: Path = typer.Option(..., "--out", "-o", help="Corpus to write (.jsonl).", show_default=False),
    origin: list[str] = typer.Option(None, "--origin", help="Only these origins: warning, collision, "
                                     "baseline_collision, safe (repeatable)."),
) -> None:
    """Export the archived (anonymised) reports as a corpus for "reports stats" or "textbank build".

    Example:

      testbed archive export out/run/archive.sqlite --origin collision --origin baseline_collision --out acc.jsonl
    """
    from testbed.archive.db import ORIGINS, Archive  # loaded when the command runs: `testbed --help` stays light

    for o in origin or []:
        if o not in ORIGINS:
            raise InputError(f"unknown origin {o!r}; expected one of {', '.join(ORIGINS)}", file="--origin")
    if not db.is_file():
        raise InputError("no such archive", file=str(db))
    with Archive(db) as archive:
        n = archive.export_jsonl(out, tuple(origin) if origin else ORIGINS)
    Console(stderr=True).print(f"wrote {n} reports to {out}")


@archive_app.command("merge")
def archive_merge(
    dest: Path = typer.Argument(..., help="Archive to merge into (created if missing).", show_default=False),
    sources: list[Path] = typer.Argument(..., help="Archives to merge from.", show_default=False),
) -> None:
    """Merge archives; episodes already in DEST (same scenario, seed and policy) are skipped.

    Example:

      testbed archive merge archive.sqlite out/run1/archive.sqlite out/run2/archive.sqlite
    """
    from testbed.archive.db import Archive  # loaded when the command runs: `testbed --help` stays light

    table = Table(title=f"merge into {dest}", title_justify="left")
    for col in ("source", "added", "duplicates"):
        table.add_column(col, justify="left" if col == "source" else "right")
    with Archive(dest) as archive:
        for src in sources:
            added, skipped = archive.merge_from(src)
            table.add_row(str(src), str(added), str(skipped))
    Console().print(table)


def register(app: typer.Typer) -> None:
    """Add this module's commands to the ``testbed`` app."""
    app.add_typer(reports_app, name="reports")
    app.add_typer(textbank_app, name="textbank")
    app.add_typer(alerts_app, name="alerts")
    app.add_typer(archive_app, name="archive")
