"""CLI command: ``search`` (falsification search around one scenario; ``--compare`` two searches)."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from envs.errors import InputError
from testbed.commands import options
from testbed.commands.run import DEFAULT_CACHE

SEARCH_HELP = """Search a scenario's parameter space for the points where the policy fails (falsification).

SPACE is a YAML file of ranges over the suite's dotted parameter paths, in the syntax of a suite's `sample`
sweep (PATH: [lo, hi] draws integers when both bounds are integers, else floats to 3 decimals; {choice: [...]}
picks one; PATH|PATH sets several together), e.g.

  ranges:
    ego.speed_kmh|actors.target.speed_kmh: [30, 80]
    actors.target.headway_s: [0.6, 2.0]
    actors.target.events[0].do.brake.decel_ms2: [2.0, 8.0]
    conditions.surface: {choice: [dry, wet, snow, ice]}

An optuna sampler (--sampler tpe, the default, cmaes or random; seeded by --seed) minimises the robustness of the
closed-loop episode: negative on a failure (minus the relative impact speed of a contact [m/s]; braking of 0.25 g
or more for nothing in a baseline-safe look-alike), else the margin (the smallest gap to the lead [m], capped at
50; the deceleration left below 0.25 g in a look-alike). Episodes run as in `testbed run`, --batch at a time on
--workers processes, or on Ray actors with --executor ray (the options of `testbed run`; the trials depend on --seed
and --batch, never on --workers or the executor). TPE's "good" trials are the failures found so far. With
--objective boundary the study minimises the robustness's magnitude instead: it looks for the edge between passing
and failing, which draws a better safety map than points deep inside the failure region.

Writes into OUT: study.sqlite3 (the optuna study: running the same search on OUT again continues it up to
--budget trials; a different search there is refused), search.json and trials.csv (every trial), found.yaml (the
failing points as ready suite entries: `testbed run OUT/found.yaml` with the same specs reproduces the failures),
search.html with safety maps (k-nearest-neighbour classification of the evaluated points on a grid, for every
pair of parameters or the --map pairs, with the grid-sweep cost it replaced), runs/ (the runner's folders).

Examples:

  testbed search scenarios/ccr.yaml -s ccrb2026-50kmh-lat0m --space bench/spaces/ccrb.yaml -p ttc-aeb -n 48 -o out/s1

  testbed search scenarios/ccr.yaml -s ccrb2026-50kmh-lat0m --space bench/spaces/ccrb.yaml -p ttc-aeb:ttc_s=2 -n 48 -o out/s2

  testbed search --compare out/s1 out/s2 --out out/s1-vs-s2   (where only one of them fails)

Exit codes: 0 no failure found, 1 failures found, 2 usage or input errors.
"""
SEARCH_HELP = SEARCH_HELP.replace("[", "\\[")
"""(Brackets escaped: the help is rendered as rich markup, where [lo, hi] would read as a tag.)"""


def _pairs(maps: list[str] | None) -> list[tuple[str, str]] | None:
    """``--map X,Y`` values as pairs."""
    if not maps:
        return None
    pairs = []
    for m in maps:
        parts = [p.strip() for p in m.split(",")]
        if len(parts) != 2 or not all(parts):
            raise InputError(f"must be two parameters X,Y (got {m!r})", file="--map")
        pairs.append((parts[0], parts[1]))
    return pairs


def search_command(
    suite: Path = typer.Argument(None, help="Suite file holding the scenario (not with --compare).", show_default=False),
    out: Path = typer.Option(..., "--out", "-o", help="Search folder (resumed when it holds this search).",
                             show_default=False),
    scenario: str = typer.Option(None, "--scenario", "-s", help="Scenario id in SUITE (as `scenarios list` shows)."),
    space: Path = typer.Option(None, "--space", help="SPACE YAML: ranges over dotted parameter paths."),
    policy: str = typer.Option("warning-aeb", "--policy", "-p", help="Policy spec NAME[:key=value,...]."),
    anticipator: str = typer.Option("ttc-oracle", "--anticipator", "-a", help="Anticipator spec."),
    driver: str = typer.Option(None, "--driver", help="Override the ego's nominal driver: sb3:<model.zip>."),
    budget: int = typer.Option(50, "--budget", "-n", help="Trials in the study (a resumed search runs the rest)."),
    sampler: str = typer.Option("tpe", "--sampler", help="tpe | cmaes | random."),
    seed: int = typer.Option(0, "--seed", help="Sampler seed."),
    batch: int = typer.Option(8, "--batch", help="Trials asked at once and run together on the workers."),
    objective: str = typer.Option("failure", "--objective", help="failure (find failures, worst first) | boundary "
                                  "(points on the pass/fail edge, for safety maps)."),
    workers: int = typer.Option(1, "--workers", "-j", help="Worker processes or Ray actors (results identical to 1)."),
    executor: str = options.EXECUTOR,
    ray_address: str = options.RAY_ADDRESS,
    ray_num_cpus: float = options.RAY_NUM_CPUS,
    ray_num_gpus: float = options.RAY_NUM_GPUS,
    maps: list[str] = typer.Option(None, "--map", help="Draw the safety map of X,Y (repeatable; default all pairs)."),
    compare: tuple[Path, Path] | None = typer.Option(None, "--compare", help="Compare two search folders A B.",
                                              show_default=False),
    cache: Path = typer.Option(DEFAULT_CACHE, "--cache", help="Baseline cache folder."),
    no_cache: bool = typer.Option(False, "--no-cache", help="Always re-simulate baselines."),
) -> None:
    """``testbed search`` (its help is :data:`SEARCH_HELP`)."""
    from testbed.pool import make_executor, prestart_workers

    prestart_workers(executor, workers)  # the workers' fork server imports while this process starts up
    # the pipeline imports the model stack (torch) and optuna: only when the command runs, not for `testbed --help`
    from testbed.runner import RunConfig
    from testbed.search import SearchConfig, compare_searches, run_search, start_search

    console = Console(stderr=True)
    pairs = _pairs(maps)
    # one executor for every batch (entered: the local pool's workers stay warm from one batch to the next)
    pool = make_executor(executor, workers, batch, ray_address=ray_address, ray_num_cpus=ray_num_cpus,
                         ray_num_gpus=ray_num_gpus)
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
               TimeRemainingColumn(), TextColumn("[red]{task.fields[failed]} failures"))
    if compare is not None:
        if suite is not None:
            raise InputError("give SUITE or --compare A B, not both", file="--compare")
        with pool, Progress(*columns[:5], console=console) as bar:
            task = bar.add_task("episodes", total=None)
            doc = compare_searches(compare[0], compare[1], out, workers=workers, executor=pool, maps=pairs,
                                   on_result=lambda _r: bar.update(task, advance=1))
        for verdict, count in doc["counts"].items():
            console.print(f"{verdict}: {count}")
        console.print(f"A = {doc['a']['label']}, B = {doc['b']['label']}; wrote {out / 'compare.html'}, "
                      f"{out / 'compare.csv'}")
        raise typer.Exit(0)
    missing = [name for name, value in (("SUITE", suite), ("--scenario", scenario), ("--space", space)) if value is None]
    if missing:
        raise InputError(f"required without --compare: {', '.join(missing)}", file=missing[0])
    config = SearchConfig(suite, scenario, space,
                          RunConfig(policy=policy, anticipator=anticipator, driver=driver,
                                    cache_dir=None if no_cache else cache),
                          sampler=sampler, seed=seed, batch=batch, objective=objective)
    started = start_search(config, out)  # bad input: exit 2 before the bar is drawn
    for pair in pairs or []:
        started[0].space.axis(pair[0]), started[0].space.axis(pair[1])
    done = started[0].trials
    with pool, Progress(*columns, console=console) as bar:
        task = bar.add_task("trials", total=budget, completed=len(done), failed=sum(1 for r in done if r.get("failure")))

        def on_batch(records: list[dict]) -> None:
            failed = bar.tasks[task].fields["failed"] + sum(1 for r in records if r.get("failure"))
            bar.update(task, advance=len(records), failed=failed)

        state = run_search(config, budget, out, workers=workers, executor=pool, on_batch=on_batch, started=started, maps=pairs)
        bar.update(task, completed=len(state.trials), failed=sum(1 for r in state.trials if r.get("failure")))
    failures = [r for r in state.trials if r.get("failure")]
    console.print(f"{len(state.trials)} trials, {len(failures)} failures "
                  f"({100.0 * len(failures) / max(1, len(state.trials)):.1f} per 100); wrote {out / 'found.yaml'}, "
                  f"{out / 'trials.csv'}, {out / 'search.html'}")
    raise typer.Exit(1 if failures else 0)


def register(app: typer.Typer) -> None:
    """Add this module's commands to the ``testbed`` app."""
    app.command("search", help=SEARCH_HELP)(search_command)
