"""Seeded fuzzing of the suite loader: every mutant of a shipped suite either loads or raises one ``InputError``.

Mutants of the shipped suites: wrong types, deletions, unknown keys, huge / NaN / inf numbers, mappings and lists
where a scalar goes, deep nesting, sweeps with huge counts or ranges, truncated files, bytes that are not UTF-8
and YAML alias bombs. Anything else escaping the loader (``TypeError``, ``OverflowError``, ``RecursionError``, a
hang) is a bug: a user gets a traceback instead of ``FILE: FIELD: REASON``.
"""

from __future__ import annotations

import copy
import math
import random
from pathlib import Path
from typing import Any

import pytest
import yaml

from envs.errors import InputError
from envs.suite import load_suite

pytestmark = pytest.mark.slow  # every test here takes seconds (many suites, simulations or renders)

ROOT = Path(__file__).resolve().parents[2]
# every catalogue file, and one suite of each clip/selection folder (train/, val/, test/): those share the catalogue's
# grammar and loader and differ only in their parameters, so each folder's other files add time, not coverage
SUITES = sorted([*(ROOT / "scenarios").glob("*.yaml"),
                 *(sorted(d.glob("*.yaml"))[0] for d in sorted((ROOT / "scenarios").iterdir())
                   if d.is_dir() and any(d.glob("*.yaml")))])
MUTANTS_PER_SUITE = 40
SEED = 20260510

ODD_VALUES: list[Any] = [
    None, True, False, 0, -1, 1.5, "", "x", "not a number", 10**30, -(10**30), 10**400, 1e308, -1e308, 5e-324,
    math.nan, math.inf, -math.inf, {}, {"a": 1}, {"min": 1}, [], [1], [1, [2, [3]]], [{"a": {}}],
    {"choice": []}, {"choice": [{"a": 1}]},
]
"""Values put where the file had something else."""

SWEEPS: list[dict] = [
    {"matrix": {"ego.speed_kmh": list(range(100)), "duration_s": list(range(1, 101)), "seed": list(range(100))}},
    {"matrix": {f"actors[0].lateral_m|p{i}": [0.0, 0.1] for i in range(40)}},
    {"matrix": {"ego.speed_kmh": [{"a": 1}, [1], None]}},
    {"sample": {"n": 10**9, "ranges": {"ego.speed_kmh": [30, 80]}}},
    {"sample": {"n": 3, "ranges": {"ego.speed_kmh": [-(10**30), 10**30]}}},
    {"sample": {"n": 3, "ranges": {"ego.speed_kmh": [-1e308, 1e308]}}},
    {"sample": {"n": 3, "ranges": {"ego.speed_kmh": [0, 10**400]}}},
    {"sample": {"n": 3, "ranges": {"ego.speed_kmh": [-math.inf, math.inf]}}},
    {"sample": {"n": 3, "ranges": {"ego.speed_kmh": [math.nan, math.nan]}}},
    {"sample": {"n": 3, "seed": 10**400, "ranges": {"ego.speed_kmh": [30, 80]}}},
    {"sample": {"n": 3, "ranges": {"ego.speed_kmh": {"choice": [{"a": 1}, [2]]}}}},
    {"perturb": {"ego.speed_kmh": [10**400, 1e308, math.inf, math.nan, {"a": 1}]}},
    {"perturb": {"ego.speed_kmh": list(range(20000))}},
    {"matrix": {"ego.speed_kmh": list(range(200))}, "perturb": {"ego.speed_kmh": list(range(1, 200))}},
]
"""Sweeps an entry gets: huge counts must be refused, not expanded; odd values reported, not crashed on."""

BOMB = "\n".join(["lol0: &l0 [lol, lol, lol, lol, lol, lol, lol, lol, lol, lol]",
                  *(f"lol{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 10)}]" for i in range(1, 10))])
"""Billion laughs: 10**9 strings if its aliases were expanded."""


def nodes(tree: Any, at: tuple = ()) -> list[tuple]:
    """Paths of every node under ``tree`` (mapping keys and list indices)."""
    out = [at]
    if isinstance(tree, dict):
        for k, v in tree.items():
            out.extend(nodes(v, (*at, k)))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            out.extend(nodes(v, (*at, i)))
    return out


def parent_and_key(tree: Any, at: tuple) -> tuple[Any, Any]:
    node = tree
    for k in at[:-1]:
        node = node[k]
    return node, at[-1]


def mutate_tree(data: dict, rng: random.Random) -> str:
    """One structural mutation of parsed suite data, dumped back to YAML text."""
    data = copy.deepcopy(data)
    paths = [p for p in nodes(data) if p]
    at = rng.choice(paths)
    parent, key = parent_and_key(data, at)
    op = rng.choice(["delete", "replace", "replace", "unknown_key", "wrap", "nest", "sweep", "bomb"])
    if op == "delete":
        del parent[key]
    elif op == "replace":
        parent[key] = copy.deepcopy(rng.choice(ODD_VALUES))
    elif op == "unknown_key":
        target = parent[key] if isinstance(parent[key], dict) else parent
        if isinstance(target, dict):
            target[rng.choice(["typo", "speed_kmhh", "expectt", "min", "choice", "n"])] = 1
        else:
            target.append({"typo": 1})
    elif op == "wrap":
        parent[key] = rng.choice([[parent[key]], {"value": parent[key]}, {str(key): parent[key]}])
    elif op == "nest":
        value: Any = parent[key]
        for _ in range(rng.choice([5, 30, 100])):  # deeper nesting: the "deep" byte mutation
            value = [value] if rng.random() < 0.5 else {"k": value}
        parent[key] = value
    elif op == "sweep":
        entry = rng.choice(data["scenarios"]) if isinstance(data.get("scenarios"), list) and data["scenarios"] else None
        if isinstance(entry, dict):
            for k in ("matrix", "sample", "perturb"):
                entry.pop(k, None)
            entry.update(copy.deepcopy(rng.choice(SWEEPS)))
    text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=10**6)
    if op == "bomb":  # an alias bomb at this node
        text = BOMB + "\n" + yaml.safe_dump(data, sort_keys=False, width=10**6)
        lines = text.splitlines()
        i = rng.randrange(10, len(lines))
        if ":" in lines[i] and not lines[i].rstrip().endswith(":"):
            lines[i] = lines[i].split(":", 1)[0] + ": *l9"
        text = "\n".join(lines) + "\n"
    return text


def mutate_bytes(raw: bytes, rng: random.Random) -> bytes:
    """A mutation of the file's bytes: truncated, non-UTF-8, a control character, a tab indent, a stray flow char,
    a value nested past any sane depth."""
    op = rng.choice(["truncate", "truncate", "latin1", "nul", "tab", "flow", "deep"])
    i = rng.randrange(len(raw))
    if op == "deep":  # a value nested past the YAML composer's recursion (or just past MAX_DEPTH)
        j = raw.find(b": ", i)
        depth = rng.choice([70, 500])
        end = raw.find(b"\n", j) if raw.find(b"\n", j) >= 0 else len(raw)
        return raw if j < 0 else raw[:j + 2] + b"[" * depth + b"1" + b"]" * depth + raw[end:]
    if op == "truncate":
        return raw[:i]
    if op == "latin1":
        return raw[:i] + b"\xe9\xff\xfe" + raw[i:]
    if op == "nul":
        return raw[:i] + b"\x00" + raw[i:]
    if op == "tab":
        j = raw.find(b"\n  ", i)
        return raw if j < 0 else raw[:j + 1] + b"\t" + raw[j + 3:]
    return raw[:i] + rng.choice([b"{", b"[", b"]", b": :", b"&", b"*nope", b"!!python/object:os.system"]) + raw[i:]


def mutants(path: Path, count: int, seed: int) -> list[tuple[str, bytes]]:
    """``count`` seeded mutants of one suite file: (label, file bytes)."""
    rng = random.Random(f"{seed}:{path.relative_to(ROOT)}")
    raw = path.read_bytes()
    data = yaml.safe_load(raw)
    out = []
    for k in range(count):
        if rng.random() < 0.25:
            out.append((f"bytes-{k}", mutate_bytes(raw, rng)))
        else:
            out.append((f"tree-{k}", mutate_tree(data, rng).encode("utf-8")))
    return out


def check_mutant(tmp: Path, label: str, content: bytes) -> str | None:
    """None when the mutant loads or raises one ``InputError`` line naming the file; else what went wrong."""
    path = tmp / f"{label}.yaml"
    path.write_bytes(content)
    try:
        load_suite(path)
    except InputError as err:
        text = str(err)
        if err.file != str(path) or "\n" in text or len(text) > 2000:
            return f"{label}: a malformed InputError: {text[:300]!r}"
    except Exception as err:  # noqa: BLE001 - the point of the test
        return f"{label}: {type(err).__name__}: {str(err)[:200]}"
    return None


@pytest.mark.parametrize("suite", SUITES, ids=lambda p: str(p.relative_to(ROOT / "scenarios")))
def test_every_mutant_loads_or_raises_one_input_error(suite, tmp_path):
    problems = [p for label, content in mutants(suite, MUTANTS_PER_SUITE, SEED)
                if (p := check_mutant(tmp_path, label, content)) is not None]
    assert not problems, "\n".join(problems[:20])


@pytest.mark.timeout(60)  # a hang guard, not a timing assertion: expanding the aliases would never finish
def test_a_billion_laughs_is_refused_before_expansion(tmp_path):
    path = tmp_path / "bomb.yaml"
    path.write_text(BOMB + "\nsuite: *l9\nscenarios: *l9\n")
    with pytest.raises(InputError) as err:
        load_suite(path)
    assert err.value.file == str(path) and "alias" in err.value.reason


def test_a_recursive_alias_is_refused(tmp_path):
    path = tmp_path / "loop.yaml"
    path.write_text("suite: s\ndefaults: &d {road: *d}\nscenarios: [{id: a, expect: {baseline: safe}}]\n")
    with pytest.raises(InputError) as err:
        load_suite(path)
    assert err.value.file == str(path) and "recursive" in err.value.reason


@pytest.mark.timeout(60)  # a hang guard: an expanded sweep of this size would not finish
@pytest.mark.parametrize("sweep", SWEEPS, ids=lambda s: f"{next(iter(s))}-{SWEEPS.index(s)}")
def test_sweeps_with_huge_counts_or_odd_values_are_refused_not_expanded(sweep, tmp_path):
    data = {"suite": "s", "defaults": {"ego": {"lane": 1, "speed_kmh": 50}, "expect": {"baseline": "collision"}},
            "scenarios": [{"id": "a", "actors": [{"id": "target", "lane": 1, "gap_m": 40, "speed_kmh": 0}], **sweep}]}
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(InputError) as err:
        load_suite(path)
    assert err.value.file == str(path) and err.value.field.startswith("scenarios[0]")


ENTRY = {"id": "a", "ego": {"lane": 1, "speed_kmh": 50}, "actors": [{"id": "target", "lane": 1, "gap_m": 40, "speed_kmh": 0}],
         "expect": {"baseline": "collision"}}


@pytest.mark.parametrize(("change", "field", "reason"), [
    ({"road": {"kind": {"a": 1}}}, "scenarios[0].road.kind", "must be one of"),
    ({"conditions": {"surface": ["dry"]}}, "scenarios[0].conditions.surface", "must be one of"),
    ({"ego": {"lane": 1, "speed_kmh": math.nan}}, "scenarios[0].ego.speed_kmh", "must be a finite number (got nan)"),
    ({"actors": [{"id": "target", "lane": 1, "gap_m": math.inf}]}, "scenarios[0].actors[0].gap_m",
     "must be a finite number (got inf)"),
    ({"params": [1]}, "scenarios[0].params", "must be a mapping"),
    ({"sample": {"n": 3, "ranges": {"ego.speed_kmh": [-(10**30), 10**30]}}}, "scenarios[0].sample.ranges.ego.speed_kmh",
     "bounds must be finite numbers"),
    ({"sample": {"n": 3, "ranges": {"ego.speed_kmh": [0, math.inf]}}}, "scenarios[0].sample.ranges.ego.speed_kmh",
     "bounds must be finite numbers"),
    ({"matrix": {1: [1, 2]}}, "scenarios[0].matrix", "a parameter path must be a non-empty string"),
    ({"matrix": {f"ego.speed_kmh|p{i}": [1, 2] for i in range(40)}}, "scenarios[0].matrix",
     "expands into 1,099,511,627,776 scenarios"),
    ({"perturb": {"ego.speed_kmh": [10**400]}}, "scenarios[0].perturb.ego.speed_kmh", "a delta must be a finite number"),
])
def test_the_escapes_found_by_fuzzing_are_input_errors(change, field, reason, tmp_path):
    """The cases that once escaped as TypeError, OverflowError or an endless expansion."""
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"suite": "s", "scenarios": [{**ENTRY, **change}]}, sort_keys=False))
    with pytest.raises(InputError) as err:
        load_suite(path)
    assert (err.value.file, err.value.field) == (str(path), field) and reason in err.value.reason


@pytest.mark.parametrize("text", ["suite: s\nscenarios: [{id: a, seed: 2024-13-45}]\n",
                                  f"suite: s\nscenarios: [{{id: a, seed: {'9' * 5000}}}]\n",
                                  "suite: s\nscenarios: [{id: a, description: " + "[" * 600 + "]" * 600 + "}]\n"])
def test_yaml_scalars_and_nesting_the_parser_refuses_are_input_errors(text, tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    with pytest.raises(InputError) as err:
        load_suite(path)
    assert err.value.file == str(path) and err.value.reason.startswith("invalid YAML")


def test_a_suite_is_refused_past_its_scenario_cap(tmp_path, monkeypatch):
    import envs.suite

    monkeypatch.setattr(envs.suite, "MAX_SCENARIOS", 5)
    entries = [{**ENTRY, "id": f"e{k}-{{speed_kmh}}", "matrix": {"ego.speed_kmh": [40, 50]}} for k in range(3)]
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"suite": "s", "scenarios": entries}, sort_keys=False))
    with pytest.raises(InputError) as err:
        load_suite(path)
    assert err.value.field == "scenarios[2].matrix" and "at most 5, 1 are left" in err.value.reason
    path.write_text(yaml.safe_dump({"suite": "s", "scenarios": entries[:2]}, sort_keys=False))
    assert len(load_suite(path).scenarios) == 4
