"""``report.html`` on a big run: ms per episode, and opening the page in headless Chromium.

    .venv/bin/python bench/report.py [--episodes 1000] [--baseline 100] [--workers 1]

A real run of two CCR scenarios (``ttc-aeb``) is cloned into ``--episodes`` episodes, every second one failing (an
unmet expectation added), so the page has the size and mix of a large regression run. Prints the report's ms per
episode with figures of the failing episodes only (the default) against ``--plots all`` measured on the first
``--baseline`` episodes in this process (what every report cost before), and, when Chromium is installed, the time
to open the page (the whole browser run against an empty page's in the same process, and the page's own load
event) and whether its summary table fits or
scrolls at 1300 px. Targets: <= 20 ms per episode; the page opens in < 2 s.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")

from envs.suite import load_suites  # noqa: E402
from testbed.browser import chromium, probe_page  # noqa: E402
from testbed.report import build_report  # noqa: E402
from testbed.results import atomic_write, dumps, file_stem, load_results  # noqa: E402
from testbed.runner import RunConfig, run_suites  # noqa: E402
from testbed.scoring import summarize  # noqa: E402


def source_run(folder: Path) -> Path:
    """A real two-episode run (results.json and episode CSVs) to clone."""
    [suite] = load_suites(["scenarios/ccr.yaml"])
    small = SimpleNamespace(suite=suite.suite, path=suite.path, scenarios=suite.scenarios[:2])
    run_suites([small], RunConfig(policy="ttc-aeb", cache_dir=None), folder)
    return folder


def clone_run(source: Path, out: Path, episodes: int) -> Path:
    """``out``: ``episodes`` copies of the source's episodes (each with its CSV), every second one failing."""
    doc = load_results(source / "results.json")
    (out / "episodes").mkdir(parents=True, exist_ok=True)
    clones = []
    for i in range(episodes):
        src = doc["episodes"][i % len(doc["episodes"])]
        ep = json.loads(json.dumps(src))
        ep["episode_id"] = f"{src['suite']}/clone-{i:05d}-{src['scenario_id']}"
        if i % 2:
            ep["passed"], ep["failures"] = False, [*ep["failures"], "min_gap_m: 0.000, expected >= 2 (cloned)"]
        else:
            ep["passed"], ep["failures"] = True, []
        shutil.copyfile(source / "episodes" / f"{file_stem(src['episode_id'])}.csv.gz",
                        out / "episodes" / f"{file_stem(ep['episode_id'])}.csv.gz")
        clones.append(ep)
    atomic_write(out / "results.json", dumps({**doc, "episodes": clones, "summary": summarize(clones, {})}).encode())
    return out


def timed_report(out: Path, plots: str, workers: int) -> float:
    """Seconds to build the report."""
    start = time.perf_counter()
    build_report(out, workers=workers, plots=plots)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--baseline", type=int, default=100, help="episodes of the --plots all baseline")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        source = source_run(root / "source")
        big = clone_run(source, root / "big", args.episodes)
        small = clone_run(source, root / "small", args.baseline)
        build_report(small, plots="failing")  # warm-up
        all_ms = timed_report(small, "all", args.workers) / args.baseline * 1e3
        failing_s = timed_report(big, "failing", args.workers)
        failing_ms = failing_s / args.episodes * 1e3
        size_mb = (big / "report.html").stat().st_size / 2**20
        print(f"{args.episodes} episodes, half failing, {args.workers} worker(s)")
        print(f"--plots all (baseline, {args.baseline} episodes) {all_ms:8.1f} ms/episode")
        print(f"--plots failing (default)             {failing_ms:8.1f} ms/episode   ratio to all "
              f"{failing_ms / all_ms:5.2f}   total {failing_s:.1f} s, page {size_mb:.1f} MiB")
        if chromium() is None:
            print("chromium: not installed (apt-get install chromium): page opening not measured")
        else:
            empty = root / "empty.html"
            empty.write_text("<!doctype html><html><body><p>empty</p></body></html>")
            start = probe_page(empty, width_px=1300)  # the browser's own start-up, the baseline of the open time
            probe = probe_page(big / "report.html", width_px=1300)
            summary = probe.tables[0]
            fits = summary["table_right_px"] <= probe.viewport_px
            layout = "fits" if fits else "scrolls" if summary["scrolls"] else "IS CUT"
            print(f"chromium: empty page {start.wall_s:.2f} s (browser start-up), report {probe.wall_s:.2f} s: opening "
                  f"the report {probe.wall_s - start.wall_s:.2f} s beyond an empty page")
            print(f"chromium open: page load event at {probe.load_ms:.0f} ms (empty page {start.load_ms:.0f} ms); "
                  f"at {probe.viewport_px} px the summary table {layout}"
                  f" (table {summary['table_width_px']} px in a {summary['box_width_px']} px box), page width "
                  f"{probe.page_width_px} px")
    print("targets: <= 20 ms per episode, page open < 2 s (timings noisy on a loaded machine; the ratio compares)")


if __name__ == "__main__":
    main()
