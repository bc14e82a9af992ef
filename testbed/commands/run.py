"""CLI commands: ``run`` (closed-loop suites → results.json, junit.xml, episode logs, report.html) and ``compare``."""

from __future__ import annotations

import os
import textwrap
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from policies.params import spec_help
from testbed.commands import options

DEFAULT_CACHE = Path(os.environ.get("TESTBED_CACHE", Path.home() / ".cache" / "anticipation-testbed")) / "baselines"

RUN_HELP = """Run suites closed-loop: each episode once without intervention (baseline) and once with the policy.

Suites are YAML suite files (or folders of them) and OpenSCENARIO files (*.xosc, a scenario or a parameter
distribution; --ego names its ego entity).

Writes OUT/results.json (schema: docs/results.md), OUT/junit.xml, OUT/episodes/<id>.csv.gz and OUT/report.html;
without --resume it first deletes those of a previous run in OUT. The report plots the episodes that failed (an
unmet expectation or an error) and summarises the passing ones; --plots all plots every episode (slower on big
runs: tens of ms per figure).

Specs are NAME[:key=value,...]:

  policies     POLICIES

  anticipators ttc-oracle[:ttc0_s=2.5,scale_s=0.3] | noisy-oracle[:shift_s=0.5,noise_std=1,dropout=0.1,
               false_alarm_rate=0.01,seed=0] | model:<checkpoint>[,key=value]

Example:

  testbed run scenarios/ --policy ttc-aeb --out out/ref

  testbed run scenarios/ccr.yaml --policy driver:reaction_s=1.5 --anticipator noisy-oracle:shift_s=0.3 --out out/new --workers 2

Every warning onset produces an alert (--alerts template, the default, is offline and deterministic; llm asks an
OpenAI-compatible endpoint and falls back to template; none switches alerts off): urgency, message and the
legality check of its recommendations, stored in results.json, the step log and the report. Every episode is
archived (anonymised accident / near-miss reports) in OUT/archive.sqlite unless --no-archive.

Beyond one machine:

  --executor ray runs the episodes on Ray actors (pip install 'anticipation-testbed\\[ray]'): a local Ray
  instance of --workers actors, or the cluster at --ray-address / $RAY_ADDRESS (every node needs the testbed
  installed); each actor reserves --ray-num-cpus and --ray-num-gpus. The actors return everything and this
  process writes it, so no shared filesystem is needed; results.json is the same as with --executor local.

    RAY_ADDRESS=ray://head:10001 testbed run scenarios/ --executor ray --workers 32 --out out/full

  --shard I/N runs a deterministic, cost-balanced 1/N of the planned episodes (one CI matrix job each);
  testbed merge joins the shard folders into one run:

    testbed run scenarios/ --shard 2/4 --out out/shard-2

    testbed merge out/shard-1 out/shard-2 out/shard-3 out/shard-4 --out out/full

Exit codes: 0 all passed, 1 failures or errors, 2 usage or input errors.
"""

RUN_HELP = RUN_HELP.replace("POLICIES\n", textwrap.indent(spec_help(), " " * 15).lstrip() + "\n")
"""The policies' lines are generated from their parameter dataclasses (:func:`policies.params.spec_help`)."""

COMPARE_HELP = """Compare two runs episode by episode; exit 1 on a regression beyond the limits (a CI gate).

A regression, each reported on a line naming its episode (or suite, or rate):

  the overall avoidance rate drops by more than --max-avoidance-drop, or the false-warning rate rises by more
  than --max-false-warning-rise (fractions: 0.05 = 5 points); an episode that ran in BASE errors in NEW;

  an episode of BASE is missing from NEW, or a suite of BASE was not run (--allow-missing lets it pass);

  an episode's verdict (its expectations) or an NHTSA FCW verdict turns from pass to fail
  (--allow-verdict-flips lets it pass);

  an episode's scenario simulates something else in NEW: its simulation hash changed, so the two are not the
  same test (--allow-changed-scenarios lets it pass). Changed expectations alone are listed, not gated.

A regression a flag lets pass is still printed, as "allowed (--flag)".

Example:

  testbed compare out/ref/results.json out/new/results.json --max-avoidance-drop 0.05
"""


def _summary_table(doc: dict) -> Table:
    table = Table(title=f"{doc['policy']} / {doc['anticipator']}", title_justify="left")
    for name in ("suite", "family", "episodes", "passed", "failed", "errors", "avoided", "avoidance", "false warn",
                 "lead median [s]", "NCAP pts", "NeuroNCAP"):
        table.add_column(name, justify="left" if name in ("suite", "family") else "right")

    def pct(v: float | None) -> str:
        return "–" if v is None else f"{100 * v:.0f}%"

    def num(v: float | None) -> str:
        return "–" if v is None else f"{v:.2f}"

    def row(suite: str, family: str, s: dict, style: str | None = None) -> None:
        table.add_row(
            suite, family, str(s["episodes"]), str(s["passed"]),
            f"[red]{s['failed']}[/]" if s["failed"] else "0", f"[red]{s['errors']}[/]" if s["errors"] else "0",
            f"{s['avoided']}/{s['baseline_collisions']}", pct(s["avoidance_rate"]),
            f"{s['false_warnings']}/{s['baseline_safe']}", num(s["warning_lead_s"]["median"]),
            f"{s['ncap_points']['sum']:g}/{s['ncap_points']['max']:.0f}", num(s["neuroncap_score"]), style=style,
        )

    for suite, s in doc["summary"]["suites"].items():
        for family, fs in s["families"].items():
            row(suite, family, fs)
        row(suite, "[b]all[/]", s, style="bold")
    row("[b]total[/]", "", doc["summary"]["overall"], style="bold")
    return table


def run_command(
    suites: list[Path] = typer.Argument(..., help="Suite files (YAML, OpenSCENARIO *.xosc) or folders of YAML suites.",
                                        show_default=False),
    out: Path = typer.Option(..., "--out", "-o", help="Output folder.", show_default=False),
    policy: str = typer.Option("warning-aeb", "--policy", "-p", help="Policy spec NAME[:key=value,...]."),
    anticipator: str = typer.Option("ttc-oracle", "--anticipator", "-a", help="Anticipator spec."),
    driver: str = typer.Option(None, "--driver", help="Override the ego's nominal driver: sb3:<model.zip>."),
    ego: str = typer.Option(None, "--ego", help="OpenSCENARIO suites: the entity that is the ego (default: Ego)."),
    workers: int = typer.Option(1, "--workers", "-j", help="Worker processes or Ray actors (results identical to 1)."),
    executor: str = options.EXECUTOR,
    ray_address: str = options.RAY_ADDRESS,
    ray_num_cpus: float = options.RAY_NUM_CPUS,
    ray_num_gpus: float = options.RAY_NUM_GPUS,
    batch_episodes: int = options.BATCH_EPISODES,
    shard: str = typer.Option(None, "--shard", help="Run shard I/N of the planned episodes (CI matrix; then "
                              "testbed merge)."),
    seed: int = typer.Option(0, "--seed", help="Offset added to every scenario's trial seeds."),
    resume: bool = typer.Option(False, "--resume", help="Continue the interrupted run in OUT (its run.json): keep "
                                "its finished episodes, run the errored and missing ones."),
    video: bool = typer.Option(False, "--video", help="Save the dashcam clip of each episode and embed it."),
    cache: Path = typer.Option(DEFAULT_CACHE, "--cache", help="Baseline cache folder."),
    no_cache: bool = typer.Option(False, "--no-cache", help="Always re-simulate baselines."),
    report: bool = typer.Option(True, "--report/--no-report", help="Write report.html."),
    plots: str = typer.Option("failing", "--plots", help="Figures in report.html: failing (the episodes that failed "
                              "or errored) | all."),
    alerts: str = typer.Option("template", "--alerts", help="Alert every warning: template | llm | none."),
    alert_rules: Path = typer.Option(None, "--alert-rules", help="Legality rule base YAML (default: the bundled one)."),
    alert_llm_url: str = typer.Option(None, "--alert-llm-url",
                                      help="OpenAI-compatible endpoint, e.g. http://127.0.0.1:8000/v1."),
    alert_llm_model: str = typer.Option(None, "--alert-llm-model", help="Model name of the llm backend."),
    alert_timeout: float = typer.Option(2.0, "--alert-timeout", help="llm timeout [s]; falls back to template."),
    alert_llm_key_env: str = typer.Option(None, "--alert-llm-key-env", help="Env var holding the API key."),
    archive: Path = typer.Option(None, "--archive", help="SQLite accident archive (default OUT/archive.sqlite)."),
    no_archive: bool = typer.Option(False, "--no-archive", help="Do not archive the run's episodes."),
) -> None:
    """``testbed run`` (its help is :data:`RUN_HELP`)."""
    from testbed.pool import prestart_workers

    prestart_workers(executor, workers)  # the workers' fork server imports while this process starts up
    # the pipeline imports the model stack (torch): only when the command runs, not for `testbed --help`
    from envs.suite import load_suites
    from testbed.campaign import prepare_campaign
    from testbed.pool import check_workers, make_executor
    from testbed.report import check_plots
    from testbed.runner import RunConfig, plan_run
    from testbed.scoring import nhtsa_fcw
    from testbed.shards import Shard

    check_plots(plots)
    check_workers(batch_episodes, "--batch-episodes")
    console = Console(stderr=True)
    part = Shard.parse(shard) if shard is not None else None
    loaded = load_suites([str(p) for p in suites], ego)
    config = RunConfig(policy=policy, anticipator=anticipator, driver=driver, seed=seed, video=video,
                       cache_dir=None if no_cache else cache)
    plan = plan_run(loaded, config, part)  # bad specs or frame rates: exit 2 before anything starts
    pool = make_executor(executor, workers, len(plan.jobs), ray_address=ray_address, ray_num_cpus=ray_num_cpus,
                         ray_num_gpus=ray_num_gpus)
    if plan.shard is not None:
        console.print(f"shard {part}: {len(plan.jobs)} of {plan.shard['planned']} episodes, expected cost "
                      f"{plan.shard['cost'] / max(plan.shard['plan_cost'], 1e-9):.1%} of the plan")
    campaign = prepare_campaign(plan, config, out, resume=resume, alerts=alerts, alert_rules=alert_rules,
                                llm_url=alert_llm_url, llm_model=alert_llm_model, alert_timeout_s=alert_timeout,
                                llm_key_env=alert_llm_key_env, archive=False if no_archive else (archive or True))
    trials = {(s.suite, s.id): s.trials for suite in loaded for s in suite.scenarios if s.expect.nhtsa_fcw}
    expects = {(s.suite, s.id): s.expect for suite in loaded for s in suite.scenarios if s.expect.nhtsa_fcw}
    fcw_done: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
               TimeRemainingColumn(), TextColumn("[red]{task.fields[failed]} failed"))
    with Progress(*columns, console=console, transient=False) as bar:
        task = bar.add_task("episodes", total=len(plan.jobs), failed=0)

        def on_result(result: Mapping[str, Any]) -> None:
            failed = bar.tasks[task].fields["failed"] + (0 if result.get("passed") else 1)
            key = (result.get("suite"), result.get("scenario_id"))
            if key in trials:  # an NHTSA FCW verdict fails once all its trials are in: count it with the failures
                fcw_done.setdefault(key, []).append(result)
                if len(fcw_done[key]) == trials[key]:
                    [verdict] = nhtsa_fcw(fcw_done[key], {key: expects[key]})
                    failed += 0 if verdict["passed"] else 1
            bar.update(task, advance=1, failed=failed)
            if result.get("status") == "error":
                bar.console.print(f"[yellow]error[/] {result['episode_id']}: {result['error']}")

        reporting: list[Progress] = []  # the report's own (transient) bar, once the episodes are done

        def on_report(total: int):
            bar.stop()
            report_bar = Progress(*columns[:5], console=console, transient=True)
            report_bar.start()
            report_task = report_bar.add_task("report", total=total)
            reporting.append(report_bar)
            return lambda: report_bar.update(report_task, advance=1)

        try:
            doc = campaign.run(workers=workers, report=report, on_result=on_result, on_report=on_report,
                               executor=pool, plots=plots, batch_episodes=batch_episodes)
        finally:
            for report_bar in reporting:
                report_bar.stop()
    Console(width=max(Console().width, 132)).print(_summary_table(doc))
    overall = doc["summary"]["overall"]
    for v in doc["summary"]["nhtsa_fcw"]:
        console.print(f"NHTSA FCW {v['suite']}/{v['scenario_id']}: TTC >= {v['ttc_s']:g} s in {v['met']}/{v['trials']} "
                      f"trials (need {v['required']}): " + ("[green]pass[/]" if v["passed"] else "[red]fail[/]"))
    console.print(f"wrote {out / 'results.json'}, {out / 'junit.xml'}" + (f", {out / 'report.html'}" if report else "")
                  + ("" if no_archive else f", {archive or out / 'archive.sqlite'}"))
    raise typer.Exit(0 if overall["all_passed"] else 1)


def compare_command(
    base: Path = typer.Argument(..., help="BASE results.json (or its folder).", show_default=False),
    new: Path = typer.Argument(..., help="NEW results.json (or its folder).", show_default=False),
    max_avoidance_drop: float = typer.Option(0.0, help="Allowed drop of the avoidance rate (fraction)."),
    max_false_warning_rise: float = typer.Option(0.0, help="Allowed rise of the false-warning rate (fraction)."),
    allow_missing: bool = typer.Option(False, "--allow-missing",
                                       help="Pass when NEW lacks episodes or suites of BASE (a partial run)."),
    allow_verdict_flips: bool = typer.Option(False, "--allow-verdict-flips",
                                             help="Pass when verdicts turn from pass to fail."),
    allow_changed_scenarios: bool = typer.Option(False, "--allow-changed-scenarios",
                                                 help="Pass when a scenario's simulation changed between the runs."),
) -> None:
    """``testbed compare`` (its help is :data:`COMPARE_HELP`)."""
    from rich.markup import escape

    from testbed.compare import compare_results  # loaded when the command runs: `testbed --help` stays light
    from testbed.results import load_results

    cmp = compare_results(load_results(base), load_results(new), max_avoidance_drop, max_false_warning_rise,
                          allow_missing=allow_missing, allow_verdict_flips=allow_verdict_flips,
                          allow_changed_scenarios=allow_changed_scenarios)
    console = Console()
    if cmp.changes:
        table = Table(title="changed episodes", title_justify="left")
        for name in ("episode", "what", "BASE", "NEW"):
            table.add_column(name)
        def fmt(v: object) -> str:
            return "–" if v is None else (f"{v:.2f}" if isinstance(v, float) else str(v))

        for c in cmp.changes:
            table.add_row(c["episode_id"], c["kind"], fmt(c["base"]), ("[red]" if c["worse"] else "[green]") + fmt(c["new"]))
        console.print(table)
    else:
        console.print("no episode changed")
    rates = Table(title="overall", title_justify="left")
    for name in ("metric", "BASE", "NEW"):
        rates.add_column(name, justify="left" if name == "metric" else "right")
    for key, (b, n) in cmp.rates.items():
        rates.add_row(key, "–" if b is None else f"{b:.3g}", "–" if n is None else f"{n:.3g}")
    console.print(rates)
    for flag, reason in cmp.allowed:  # one unwrapped line each, so that CI logs can be grepped by episode
        console.print(f"[yellow]allowed ({flag}):[/] {escape(reason)}", soft_wrap=True)
    for reason in cmp.regressions:
        console.print(f"[red]regression:[/] {escape(reason)}", soft_wrap=True)
    if not cmp.regressions:
        console.print("[green]no regression[/]")
    raise typer.Exit(1 if cmp.regressions else 0)


MERGE_HELP = """Join the output folders of one plan's shards (testbed run --shard I/N) into one run in OUT.

OUT gets what the unsharded run would have written: results.json (episodes in plan order, the summary and the
NHTSA FCW verdicts over all shards), junit.xml, report.html, the step logs and clips, and archive.sqlite (the
shards' archives, deduplicated).

Refused with exit 2, naming the folder and field: shards of different plans (suites, specs, seed, alert backend,
checkpoint digests, shard count, archive salt), an archive in some shards only, overlapping shards, missing
shards.

Example (the merge job of a CI matrix; see the README):

  testbed merge shards/shard-1 shards/shard-2 shards/shard-3 shards/shard-4 --out out/full

Exit codes: 0 all passed, 1 failures or errors, 2 usage or input errors.
"""


def merge_command(
    folders: list[Path] = typer.Argument(..., help="Shard output folders (each a testbed run --shard I/N).",
                                         show_default=False),
    out: Path = typer.Option(..., "--out", "-o", help="Output folder of the merged run.", show_default=False),
    report: bool = typer.Option(True, "--report/--no-report", help="Write report.html."),
    workers: int = typer.Option(1, "--workers", "-j", help="Processes drawing the report's figures."),
) -> None:
    """``testbed merge`` (its help is :data:`MERGE_HELP`)."""
    from testbed.merge import merge_runs  # loaded when the command runs: `testbed --help` stays light

    console = Console(stderr=True)
    with Progress(*(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn()),
                  console=console, transient=True) as bar:
        task = bar.add_task("report", total=None)
        doc = merge_runs(folders, out, report=report, workers=workers, progress=lambda: bar.advance(task))
    Console(width=max(Console().width, 132)).print(_summary_table(doc))
    console.print(f"merged {len(folders)} shards, {len(doc['episodes'])} episodes: wrote {out / 'results.json'}, "
                  f"{out / 'junit.xml'}" + (f", {out / 'report.html'}" if report else ""))
    raise typer.Exit(0 if doc["summary"]["overall"]["all_passed"] else 1)


def register(app: typer.Typer) -> None:
    """Add this module's commands to the ``testbed`` app."""
    app.command("run", help=RUN_HELP)(run_command)
    app.command("compare", help=COMPARE_HELP)(compare_command)
    app.command("merge", help=MERGE_HELP)(merge_command)
