"""Run every benchmark under ``bench/`` in turn, each in its own process (``make bench``).

Each benchmark prints its own table with ratios against a baseline measured in the same process, so the numbers
stay comparable on a noisy machine. ``bench/anticipation.py`` (offline + closed-loop model results that feed
``bench/RESULTS.md``) and ``bench/learned_braking.py`` (a training run and three campaigns) are left out: they are
long and run on their own.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

BENCH_DIR = Path(__file__).resolve().parent
SKIP = {"run_all.py", "anticipation.py", "learned_braking.py"}


def main() -> int:
    failed = []
    for script in sorted(BENCH_DIR.glob("*.py")):
        if script.name in SKIP:
            continue
        print(f"\n=== {script.relative_to(BENCH_DIR.parent)}", flush=True)
        if subprocess.run([sys.executable, str(script)], cwd=BENCH_DIR.parent).returncode != 0:
            failed.append(script.name)
    if failed:
        print(f"\nfailed: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
