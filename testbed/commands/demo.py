"""CLI commands: demo (registered by :func:`register`)."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TaskID, TextColumn, TimeElapsedColumn

from testbed.commands import options


def demo_cmd(
    out: Path = typer.Option(Path("out/demo"), "--out", "-o", help="Output folder."),
    quick: bool = typer.Option(False, "--quick", help="Two scenarios only (one crash, one look-alike): seconds."),
    suite: Path = typer.Option(Path("scenarios/demo.yaml"), "--suite", help="Regression suite to run."),
    checkpoint: Path = typer.Option(Path("model/checkpoints/default/model.safetensors"), "--checkpoint",
                                    help="Model checkpoint (default: the shipped one)."),
    workers: int = typer.Option(2, "--workers", "-j", help="Worker processes per run (results identical to 1)."),
    executor: str = options.EXECUTOR,
    ray_address: str = options.RAY_ADDRESS,
    ray_num_cpus: float = options.RAY_NUM_CPUS,
    ray_num_gpus: float = options.RAY_NUM_GPUS,
    report: bool = typer.Option(True, "--report/--no-report", help="Write report.html for each run."),
    strict: bool = typer.Option(False, "--strict", help="Exit 1 when an episode of the model run fails its expectations."),
) -> None:
    """Run the default regression suite with the shipped model, beside ttc-aeb and no braking.

    Three runs of the suite: the model with warning-aeb (OUT/model), the reference AEB on perfect state ttc-aeb
    (OUT/ttc-aeb), and the model's warnings without braking (OUT/none). Each writes results.json, junit.xml,
    episode logs, report.html (with the alert of every warning) and archive.sqlite; OUT/comparison.json holds the
    table printed at the end and OUT/warning.mp4 the dashcam of the model's earliest warning in a crash scenario.

    Example:

      testbed demo --out out/demo            # what `make demo` runs

      testbed demo --quick --out out/quick   # two scenarios, a few seconds
    """
    from testbed.pool import make_executor, prestart_workers  # light (Ray itself loads only for --executor ray)

    prestart_workers(executor, workers)  # the workers' fork server imports while this process starts up
    from testbed.demo import run_demo  # loaded when the command runs: `testbed --help` stays light

    pool = make_executor(executor, workers, 2, ray_address=ray_address, ray_num_cpus=ray_num_cpus,
                         ray_num_gpus=ray_num_gpus)

    console = Console(stderr=True)
    columns = (TextColumn("{task.description:>8}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
               TextColumn("[red]{task.fields[failed]} failed"))
    with pool, Progress(*columns, console=console) as bar:  # entered: the workers (or Ray actors) serve every run
        tasks: dict[str, TaskID] = {}

        def on_run(name: str, total: int) -> None:
            tasks[name] = bar.add_task(name, total=total, failed=0)

        def on_result(name: str, result: dict) -> None:
            task = tasks[name]
            bar.update(task, advance=1, failed=bar.tasks[task].fields["failed"] + (0 if result.get("passed") else 1))

        result = run_demo(out, quick=quick, suite_path=suite, checkpoint=checkpoint, workers=workers, report=report,
                          on_result=on_result, on_run=on_run, executor=pool)
    Console(width=max(Console().width, 120)).print(result["table"])  # readable in CI logs (80 columns) too
    model = result["runs"]["model"]["summary"]["overall"]
    Console().print(f"model run: {model['passed']}/{model['episodes']} passed — outputs in {out}"
                    + (f", video {result['video']}" if result["video"] else ""))
    if strict and (model["failed"] or model["errors"]):
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    """Add this module's commands to the ``testbed`` app."""
    app.command("demo")(demo_cmd)
