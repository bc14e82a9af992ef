"""CLI commands: render (registered by :func:`register`).

``testbed render SUITE --scenario ID --out FILE`` plays one scenario without any intervention (the ego's nominal
driver only) and writes what the dashcam and/or the top-down view see as MP4, GIF or a folder of PNGs.
"""

from __future__ import annotations

import difflib
import math
import os
import re
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from envs.errors import InputError

VIEWS = ("dashcam", "topdown", "both")
TOPDOWN_VIEW_M = 80.0
"""Length of road the top-down view shows across its width [m]."""


def parse_size(text: str) -> tuple[int, int]:
    """``"640x360"`` → (640, 360); bad input raises :class:`InputError` on ``--size``."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text)
    if not match:
        raise InputError(f"must be WIDTHxHEIGHT, e.g. 640x360 (got {text!r})", field="--size")
    width, height = int(match.group(1)), int(match.group(2))
    if not (16 <= width <= 4096 and 16 <= height <= 4096):
        raise InputError(f"each side must be 16..4096 px (got {width}x{height})", field="--size")
    return width, height


def find_scenario(suite, scenario_id: str):  # noqa: ANN001, ANN201 - envs.suite types
    """The scenario with this id; an unknown id raises :class:`InputError` listing the close matches."""
    if scenario_id in suite.ids:
        return suite.get(scenario_id)
    close = difflib.get_close_matches(scenario_id, suite.ids, n=5, cutoff=0.5)
    hint = f"close matches: {', '.join(close)}" if close else f"{len(suite.ids)} ids, see `testbed scenarios list`"
    raise InputError(f"no scenario {scenario_id!r} ({hint})", file=str(suite.path), field="--scenario")


def render_scenario(
    suite_path: Path,
    scenario_id: str,
    out: Path,
    view: str = "both",
    size: tuple[int, int] = (640, 360),
    seed: int | None = None,
    console: Console | None = None,
) -> dict:
    """Play ``scenario_id`` of the suite with no intervention, write its frames to ``out``; returns a summary dict."""
    os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")
    # the simulator and the renderers load highway-env and OpenCV: only when the command runs
    from envs.camera import Dashcam, TopDown, side_by_side
    from envs.camera.video import VideoWriter, video_kind
    from envs.loop import episode_steps
    from envs.suite import load_suite

    if view not in VIEWS:
        raise InputError(f"must be one of {', '.join(VIEWS)} (got {view!r})", field="--view")
    video_kind(out)  # reject an unknown suffix before simulating anything
    suite = load_suite(suite_path)
    scenario = find_scenario(suite, scenario_id)
    width, height = size
    total = int(math.ceil(scenario.duration_s * scenario.fps)) + 1
    columns = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    views: list = []

    def frame_of(step_truth):  # noqa: ANN001, ANN202
        panels = [v.render(step_truth) for v in views]
        return panels[0] if len(panels) == 1 else side_by_side(panels, captions=("dashcam", "top-down"))

    with VideoWriter(out, scenario.fps) as writer, Progress(*columns, console=console, transient=True) as bar:
        task = bar.add_task(f"render {scenario.id}", total=total)
        for step in episode_steps(scenario, seed):  # the baseline: no intervention
            if not views:  # the road exists once the episode has been reset
                road = step.frames.env.road
                if view in ("dashcam", "both"):
                    views.append(Dashcam(road, step.episode, width, height))
                if view in ("topdown", "both"):
                    views.append(TopDown(road, width, height, scaling=width / TOPDOWN_VIEW_M))
            truth = step.truth
            writer.append(frame_of(truth))
            bar.advance(task)
    return {
        "scenario": scenario.id,
        "frames": writer.count,
        "fps": scenario.fps,
        "out": str(writer.path),
        "collision": truth.collision.actor_id if truth.collision else None,
        "time_s": truth.time_s,
    }


def register(app: typer.Typer) -> None:
    """Add this module's commands to the ``testbed`` app."""

    @app.command(
        "render",
        help=(
            "Play one scenario without intervention and write what the dashcam and/or the top-down view see.\n\n"
            "The output format follows --out: .mp4 (H.264, plays in browsers), .gif, or a folder of PNG frames.\n\n"
            "Example:\n\n"
            "  testbed render scenarios/cut-in.yaml --scenario cut-in-20m-60kmh-lane0 --view both --out cutin.mp4"
        ),
    )
    def render_command(
        suite: Path = typer.Argument(..., help="suite YAML file", exists=False),
        scenario: str = typer.Option(..., "--scenario", "-s", help="scenario id (see `testbed scenarios list`)"),
        out: Path = typer.Option(..., "--out", "-o", help="output: FILE.mp4, FILE.gif or a folder for PNGs"),
        view: str = typer.Option("both", "--view", help="dashcam | topdown | both (side by side)"),
        size: str = typer.Option("640x360", "--size", help="size of each view in pixels, WIDTHxHEIGHT"),
        seed: Optional[int] = typer.Option(None, "--seed", help="episode seed (default: the scenario's seed)"),
    ) -> None:
        if not suite.is_file():
            raise InputError("no such suite file", file=str(suite))
        console = Console(stderr=True)
        summary = render_scenario(suite, scenario, out, view=view, size=parse_size(size), seed=seed, console=console)
        hit = f", collision with {summary['collision']}" if summary["collision"] else ", no collision"
        console.print(
            f"wrote {summary['out']}: {summary['frames']} frames at {summary['fps']} fps "
            f"({summary['time_s']:.2f} s{hit})"
        )
