"""Command-line usage errors: one line on stderr, exit code 2, no traceback.

The in-process cases call :func:`testbed.cli.main`, the function the ``testbed`` console script runs (checked
against ``pyproject.toml``); typer's ``CliRunner`` would not do: it invokes the app in standalone mode, past
``main``'s handler. A few cases also run the real executable.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import tomllib

from testbed.cli import main

ROOT = Path(__file__).resolve().parents[2]
SUITE = """\
suite: mini
scenarios:
  - id: ccrs
    ego: {speed_kmh: 40}
    actors: [{id: gvt, lane: 0, gap_m: 40.0, speed_kmh: 0}]
    expect: {baseline: collision}
"""

CASES = [
    # (command line with SUITE / FILE placeholders, text the one line must hold)
    (["run", "SUITE", "--out", "OUT", "--no-such-option"], "testbed run: No such option: --no-such-option"),
    (["run", "SUITE", "--out", "OUT", "--wokers", "2"], "Possible options: --alerts, --workers"),
    (["runn"], "No such command 'runn'. Did you mean 'run'?"),
    (["scenarios", "shwo", "SUITE"], "Did you mean 'show'?"),
    (["run", "SUITE", "--out", "OUT", "--workers", "abc"], "Invalid value for '--workers'"),
    (["run", "SUITE", "--out", "OUT", "--policy"], "Option '--policy' requires an argument"),
    (["scenarios", "show"], "testbed scenarios show: Missing argument"),
    (["compare", "SUITE"], "testbed compare: Missing argument"),
    (["run", "SUITE"], "Missing option '--out'"),
    (["run", "SUITE", "--out", "FILE"], "FILE: exists and is not a folder"),
    (["run", "SUITE", "--out", "FILE/sub"], "FILE/sub: a part of this path is a file, not a folder"),
]


@pytest.fixture
def paths(tmp_path) -> dict[str, str]:
    suite = tmp_path / "mini.yaml"
    suite.write_text(SUITE)
    file = tmp_path / "notes.txt"
    file.write_text("a file, not a folder\n")
    return {"SUITE": str(suite), "FILE": str(file), "OUT": str(tmp_path / "out")}


def fill(argv: list[str], paths: dict[str, str]) -> list[str]:
    out = []
    for arg in argv:
        for name, value in paths.items():
            arg = arg.replace(name, value)
        out.append(arg)
    return out


def test_main_is_the_console_script():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["testbed"] == "testbed.cli:main"


@pytest.mark.parametrize(("argv", "expected"), CASES, ids=[" ".join(c[0]) for c in CASES])
def test_a_usage_error_is_one_line_and_exit_2(argv, expected, paths, capsys):
    rc = main(fill(argv, paths))
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert rc == 2, captured.err
    assert len(lines) == 1 and lines[0].startswith("error: "), captured.err
    assert fill([expected], paths)[0] in lines[0]
    assert "Traceback" not in captured.err + captured.out
    assert not (Path(paths["OUT"]) / "results.json").exists()


def test_a_group_without_its_command_shows_its_help_and_exits_2(capsys):
    assert main(["scenarios"]) == 2
    captured = capsys.readouterr()
    assert "validate" in captured.out + captured.err and "Traceback" not in captured.out + captured.err


def executable() -> list[str]:
    """The installed ``testbed`` script next to this interpreter, else the module run as a script."""
    script = shutil.which("testbed", path=str(Path(sys.executable).parent))
    return [script] if script else [sys.executable, "-m", "testbed.cli"]


@pytest.mark.parametrize(("argv", "expected"), [CASES[0], CASES[2], CASES[4], CASES[6], CASES[9]],
                         ids=lambda c: " ".join(c) if isinstance(c, list) else None)
def test_the_real_executable_reports_usage_errors_in_one_line(argv, expected, paths):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([*executable(), *fill(argv, paths)], capture_output=True, text=True, env=env,
                          cwd=ROOT, timeout=120)
    lines = proc.stderr.splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and fill([expected], paths)[0] in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout


def test_start_up_imports_no_heavy_dependency():
    """``testbed --help`` stays fast by importing no numerical stack: the commands import torch, numpy, gymnasium,
    highway-env, OpenCV and pandas only when they run (wall-clock itself is bench territory, not a test's)."""
    heavy = ["torch", "numpy", "gymnasium", "highway_env", "cv2", "pandas", "matplotlib", "stable_baselines3", "ray"]
    code = "import sys, testbed.cli\nprint(' '.join(m for m in sys.argv[1:] if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code, *heavy], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.split() == []
