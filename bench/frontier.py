"""The operating-point frontier of a shipped checkpoint: false warnings against warning lead, on val and on test.

    .venv/bin/python bench/frontier.py [--model model|objects] [--sets val test] [--workers 2]

A diagnostic, not a selection: the shipped operating point stays the one ``make model`` chose on ``scenarios/val/``
alone (``testbed/selection.py``). It answers the question a missed false-warning target raises: is there *any*
threshold and k-of-n at which this model's warnings on ``scenarios/test/`` meet the target, and what lead is left
there? It uses stage 1 of the selection as it is: one ``none``-policy run per set records the probability of the
checkpoint's read-out at every step; until its first warning an intervention run is the baseline step for step, so
each point's false warnings (baseline-safe episodes warned) and its warning lead before each baseline contact
(capped at 3 s, unwarned = 0) follow exactly from the stream (``testbed.selection.stream_score``).

Writes ``bench/out/frontier-<model>.json``, a plot ``bench/out/frontier-<model>.png`` (false-warning rate against
mean lead, one curve per set and k-of-n, the shipped point marked) and prints a markdown table.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import asdict
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.anticipation import RECIPES, checkpoint_of  # noqa: E402
from envs.suite import load_suites  # noqa: E402
from model.anticipator import OperatingPoint  # noqa: E402
from model.learned import LearnedAnticipator  # noqa: E402
from testbed.runner import RunConfig, run_suites  # noqa: E402
from testbed.selection import SelectionGrid, anticipator_spec, read_streams, stream_score  # noqa: E402

SETS = {"val": ["scenarios/val"], "test": ["scenarios/test"]}
GRID = SelectionGrid(thresholds=(0.7, 0.8, 0.85, 0.9, 0.95, 0.98, 0.99), debounce=((1, 1), (2, 3), (3, 5), (5, 8)),
                     hold_s=(0.0,))
"""The selection's thresholds from 0.7 up, two finer near 1, and a longer debounce (5 of 8); the checkpoint's own
threshold and k-of-n are added to it (:func:`grid_with`)."""


def grid_with(point: OperatingPoint) -> SelectionGrid:
    """:data:`GRID` with ``point``'s threshold and k-of-n among its own."""
    thresholds = tuple(sorted(set(GRID.thresholds) | {point.threshold}))
    debounce = GRID.debounce + (((point.k, point.n),) if (point.k, point.n) not in GRID.debounce else ())
    return SelectionGrid(thresholds=thresholds, debounce=debounce, hold_s=GRID.hold_s, lead_cap_s=GRID.lead_cap_s)


def frontier(checkpoint: Path, readout: str, set_name: str, out: Path, workers: int,
             grid: SelectionGrid = GRID) -> list[dict]:
    """Every grid point's stage-1 numbers on one set (a ``none``-policy run of ``readout`` under ``out``)."""
    run_out = out / set_name
    results = run_suites(load_suites(SETS[set_name]), RunConfig(policy="none", anticipator=anticipator_spec(checkpoint, readout),
                                                                cache_dir=out / "baselines"), run_out, workers=workers)
    streams = read_streams(results, run_out)
    safe = sum(s.contact_s is None for s in streams)
    rows = []
    for point in grid.points():
        score = stream_score(streams, point, grid.lead_cap_s)
        rows.append({**asdict(point), **score, "baseline_safe": safe,
                     "false_warning_rate": score["false_warnings"] / safe if safe else 0.0})
    return rows


def plot(doc: dict, path: Path, grid: SelectionGrid = GRID) -> None:
    """False-warning rate against mean lead, a curve per set and k-of-n; the shipped point circled."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
    shipped = doc["operating_point"]
    for (set_name, rows), colour in zip(doc["sets"].items(), ("tab:blue", "tab:red")):
        for (k, n), style in zip(grid.debounce, ("-", "--", "-.", ":", (0, (1, 4)))):
            pts = sorted((r for r in rows if (r["k"], r["n"]) == (k, n)), key=lambda r: r["threshold"])
            ax.plot([100 * r["false_warning_rate"] for r in pts], [r["mean_lead_s"] for r in pts], style, color=colour,
                    marker=".", label=f"{set_name}, {k}/{n}")
        mine = next((r for r in rows if (r["threshold"], r["k"], r["n"]) == (shipped["threshold"], shipped["k"],
                                                                              shipped["n"])), None)
        if mine is not None:
            ax.plot(100 * mine["false_warning_rate"], mine["mean_lead_s"], "o", ms=11, mfc="none", color=colour)
    ax.axvline(5.0, color="grey", lw=0.8)
    ax.set_xlabel("false warnings [% of baseline-safe episodes]")
    ax.set_ylabel("mean warning lead, unwarned = 0, capped 3 s [s]")
    ax.set_title(f"{doc['model']}: operating points (circled: the shipped one, chosen on val)")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", choices=list(RECIPES), default="model")
    ap.add_argument("--sets", nargs="+", choices=list(SETS), default=list(SETS))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "out")
    args = ap.parse_args(argv)
    checkpoint = checkpoint_of(args.model)
    shipped = LearnedAnticipator.from_checkpoint(checkpoint)  # the stored operating point and read-out, as runs read them
    point, readout = shipped.operating_point, shipped.readout
    work = args.out / "runs" / f"frontier-{args.model}"
    grid = grid_with(point)
    doc = {"model": args.model, "checkpoint": str(checkpoint.relative_to(ROOT)) if checkpoint.is_relative_to(ROOT)
           else str(checkpoint), "readout": readout, "operating_point": asdict(point),
           "sets": {s: frontier(checkpoint, readout, s, work, args.workers, grid) for s in args.sets}}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"frontier-{args.model}.json").write_text(json.dumps(doc, indent=1) + "\n")
    plot(doc, args.out / f"frontier-{args.model}.png", grid)
    print("| threshold | k/n | " + " | ".join(f"{s}: false warnings | {s}: warned | {s}: lead mean [s]" for s in doc["sets"])
          + " |")
    print("|---|---|" + "---|---|---|" * len(doc["sets"]))
    first = next(iter(doc["sets"].values()))
    for i, r in enumerate(first):
        cells = []
        for rows in doc["sets"].values():
            q = rows[i]
            cells += [f"{q['false_warnings']}/{q['baseline_safe']} ({100 * q['false_warning_rate']:.1f} %)",
                      f"{q['warned_crashes']}/{q['crashes']}", f"{q['mean_lead_s']:.2f}"]
        mark = " (shipped)" if (r["threshold"], r["k"], r["n"]) == (point.threshold, point.k, point.n) else ""
        print(f"| {r['threshold']:g}{mark} | {r['k']}/{r['n']} | " + " | ".join(cells) + " |")
    print(f"\nwrote {args.out / f'frontier-{args.model}.json'} and .png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
