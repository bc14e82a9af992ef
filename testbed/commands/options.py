"""Command-line options that several commands share, declared once (``testbed run`` and ``testbed demo`` both
take the executor options): use them as parameter defaults, e.g. ``executor: str = options.EXECUTOR``."""

from __future__ import annotations

import typer

EXECUTOR = typer.Option("local", "--executor", help="Where episodes run: local (process pool) | ray.")
RAY_ADDRESS = typer.Option(None, "--ray-address", envvar="RAY_ADDRESS",
                           help="Ray cluster to join (default: a local Ray instance of --workers actors).")
RAY_NUM_CPUS = typer.Option(1.0, "--ray-num-cpus", help="CPUs each Ray actor reserves.")
RAY_NUM_GPUS = typer.Option(0.0, "--ray-num-gpus", help="GPUs each Ray actor reserves (0.5 shares one).")
BATCH_EPISODES = typer.Option(1, "--batch-episodes", "-B",
                              help="Episodes each worker advances in lockstep, their dashcam frames encoded as one "
                              "batch (a frame-encoding model runs faster; results identical to 1).")
