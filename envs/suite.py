"""Suite files: YAML loading, ``defaults`` merge, sweep expansion and validation.

A suite file holds ``suite`` (id), ``description``, ``defaults`` and ``scenarios``. ``defaults`` is deep-merged
under every scenario entry (mappings merge, lists replace), except ``expect``: an entry that gives ``expect``
states its expectations as a whole and the default ``expect`` does not apply to it (:data:`REPLACED_KEYS`), so
a safe look-alike in a suite of crash scenarios does not inherit ``warning_lead_s``. An entry may carry one
sweep, expanded into several scenarios:

* ``matrix: {PATH: [v1, v2, ...], ...}`` — the full grid over dotted parameter paths;
* ``sample: {n: N, seed: S, ranges: {PATH: [lo, hi] | {choice: [...]}}}`` — N seeded random draws
  (integers when both bounds are integers, else floats rounded to 3 decimals);
* ``perturb: {PATH: [delta | value, ...]}`` — robustness variants next to the nominal one, one change at a time:
  numbers are added to the nominal value (speed ±5 km/h), anything else replaces it (``lighting: [night_unlit]``).

``perturb`` combines with ``matrix`` or ``sample`` (applied to each of their variants). A ``matrix`` or ``sample``
key may link several paths with ``|`` to sweep them together (``ego.speed_kmh|actors.target.speed_kmh``). A PATH is dotted, with
list indices or actor ids: ``ego.speed_kmh``, ``actors[0].lateral_m``, ``actors.target.events[0].do.brake.decel_ms2``.
Ids are templated with ``{PATH}`` or ``{last_name}`` placeholders (``ccrs-{speed_kmh}kmh``); without placeholders
a matrix appends its values (``ccrb-30``), a sample its draw number (``s-007``), a perturbation ``~NAME+DELTA`` or
``~NAME-VALUE``. Every problem raises :class:`envs.errors.InputError` naming file and field, malformed YAML,
YAML aliases that would expand past :data:`MAX_NODES` (a "billion laughs") or nest past :data:`MAX_DEPTH`, and
sweeps that would expand an entry past :data:`MAX_VARIANTS` or a suite past :data:`MAX_SCENARIOS` included: they are
refused before anything is expanded.
"""

from __future__ import annotations

import copy
import itertools
import math
import re
import reprlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from highway_env import utils as hw_utils
from pydantic import ValidationError

from envs.errors import InputError
from envs.road import APPROACH_CORNER, build_road, route_pose
from envs.scenario import VRU_TYPES, ActorConfig, Scenario, SuiteFile
from envs.sync import (
    APPROACH_SIDE,
    PathStart,
    approach_distance_m,
    approach_start,
    lane_lateral_m,
    obstruction_poses,
    path_start,
)
from envs.vehicles import DIMENSIONS, KMH, start_offset_m

SWEEP_KEYS = ("matrix", "sample", "perturb")
REPLACED_KEYS = ("expect",)
"""Keys an entry gives as a whole: its value replaces the one in ``defaults`` instead of merging with it."""
MAX_NODES = 1_000_000
"""Most values (mappings, lists, scalars) a suite file may hold once its YAML aliases are expanded."""
MAX_DEPTH = 64
"""Deepest nesting of mappings and lists in a suite file."""
MAX_VARIANTS = 10_000
"""Most scenarios one entry's sweeps (matrix or sample, times perturb) may expand into."""
MAX_SCENARIOS = 20_000
"""Most scenarios one suite file may expand into."""
SAMPLE_BOUND = 1e12
"""Largest magnitude of a ``sample`` range bound and of a ``perturb`` delta and its nominal value."""
_PLACEHOLDER = re.compile(r"\{([^{}]+)\}")
_TOKEN = re.compile(r"^([^\[\]]+)((?:\[\d+\])*)$")


@dataclass(frozen=True)
class Suite:
    """A loaded suite: its id, description, source file and expanded, validated scenarios."""

    suite: str
    description: str
    path: Path
    scenarios: list[Scenario] = field(default_factory=list)

    @property
    def ids(self) -> list[str]:
        return [s.id for s in self.scenarios]

    def get(self, scenario_id: str) -> Scenario:
        """The scenario with this id."""
        for scenario in self.scenarios:
            if scenario.id == scenario_id:
                return scenario
        raise InputError(f"no scenario {scenario_id!r} in suite {self.suite!r}", file=str(self.path), field="id")


# ------------------------------------------------------------------------------------------------ loading


def suite_files(paths: Iterable[str | Path], recursive: bool = False) -> list[Path]:
    """The suite files that ``paths`` name: a file as given; a directory its ``*.yaml`` / ``*.yml`` files and its
    OpenSCENARIO ``*.xosc`` scenario and distribution files (catalogs left out), in name order, with those of every
    folder below it when ``recursive`` (a clone of Euro NCAP's OpenSCENARIO files, say). A directory that holds
    none is an :class:`InputError`."""
    files: list[Path] = []
    for p in paths:
        path = Path(p)
        if not path.is_dir():
            files.append(path)
            continue
        pattern = "**/*" if recursive else "*"
        found = sorted(f for f in path.glob(pattern) if f.is_file() and (
            f.suffix.lower() in (".yaml", ".yml") or (f.suffix.lower() == ".xosc" and not _is_catalog(f))))
        if not found:
            raise InputError("no suite files (*.yaml, *.yml, *.xosc) in this directory"
                             + (" or below it" if recursive else ""), file=str(path))
        files.extend(found)
    return files


def _is_catalog(path: Path) -> bool:
    """Whether an ``*.xosc`` file is an OpenSCENARIO catalog (read through a scenario's CatalogLocations)."""
    from envs.openscenario import is_catalog_file  # the XML importer loads for .xosc files only

    return is_catalog_file(path)


def load_suites(paths: Iterable[str | Path], ego: str | None = None) -> list[Suite]:
    """Load suite files (:func:`suite_files`: a directory contributes its YAML and OpenSCENARIO files in name
    order); a ``*.xosc`` file is read as OpenSCENARIO (:mod:`envs.openscenario`; ``ego`` names its ego entity)."""
    suites = [load_suite(f, ego) for f in suite_files(paths)]
    seen: dict[str, Path] = {}
    for s in suites:
        if s.suite in seen:
            raise InputError(f"duplicate suite id {s.suite!r} (also in {seen[s.suite]})", file=str(s.path), field="suite")
        seen[s.suite] = s.path
    return suites


def load_suite(path: str | Path, ego: str | None = None) -> Suite:
    """Load, expand and validate one suite file: YAML, or OpenSCENARIO for ``*.xosc`` (``ego``: the name of
    its ego entity, default ``Ego`` in any case)."""
    path = Path(path)
    fname = str(path)
    if path.suffix.lower() == ".xosc":
        from envs.openscenario import load_openscenario  # the XML/OpenDRIVE importer loads for .xosc files only

        return load_openscenario(path, ego)
    data = read_yaml(path)
    return parse_suite(data, fname, path)


def read_yaml(path: str | Path) -> Any:
    """The data of a YAML file, read with ``yaml.safe_load``; an unreadable file or malformed YAML is one
    :class:`InputError` naming the file (and the line)."""
    path = Path(path)
    fname = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("no such file", file=fname) from None
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(f"cannot read ({err.__class__.__name__}: {err})", file=fname) from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise InputError(f"invalid YAML: {where}{problem}", file=fname) from None
    except RecursionError:
        raise InputError(f"invalid YAML: nested too deeply (at most {MAX_DEPTH} levels)", file=fname) from None
    except (ValueError, OverflowError) as err:  # a scalar the YAML constructors refuse (a 5,000-digit int, 2024-13-45)
        raise InputError(f"invalid YAML: {_show(str(err).splitlines()[0] if str(err) else err)}", file=fname) from None


def parse_suite(data: Any, fname: str, path: Path | None = None) -> Suite:
    """Expand and validate already-parsed suite data (``fname`` names the source in errors)."""
    if not isinstance(data, dict):
        raise InputError(f"must be a mapping with suite, description, defaults, scenarios (got {_kind(data)})", file=fname)
    check_size(data, fname)
    try:
        top = SuiteFile.model_validate(data)
    except ValidationError as err:
        raise _input_error(err, fname, "") from None
    scenarios: list[Scenario] = []
    first_at: dict[str, int] = {}
    for i, entry in enumerate(top.scenarios):
        where = f"scenarios[{i}]"
        if not isinstance(entry, dict):
            raise InputError(f"must be a mapping (got {_kind(entry)})", file=fname, field=where)
        for scenario in _expand_entry(entry, top.defaults, top.suite, fname, where, MAX_SCENARIOS - len(scenarios)):
            if scenario.id in first_at:
                raise InputError(f"duplicate scenario id {scenario.id!r} (first at scenarios[{first_at[scenario.id]}])",
                                 file=fname, field=f"{where}.id")
            first_at[scenario.id] = i
            scenarios.append(scenario)
    return Suite(suite=top.suite, description=top.description, path=path or Path(fname), scenarios=scenarios)


# -------------------------------------------------------------------------------------------- expansion


def check_size(data: Any, fname: str) -> None:
    """Refuse parsed YAML that nests past :data:`MAX_DEPTH`, holds a recursive alias, or would hold more than
    :data:`MAX_NODES` values with its aliases expanded (a "billion laughs"); linear in the distinct nodes."""
    sizes: dict[int, int] = {}
    open_: set[int] = set()

    def size(node: Any, depth: int) -> int:
        if not isinstance(node, (dict, list)):
            return 1
        if id(node) in sizes:
            return sizes[id(node)]
        if id(node) in open_:
            raise InputError("a recursive YAML alias (a value that contains itself)", file=fname)
        if depth > MAX_DEPTH:
            raise InputError(f"nested too deeply (at most {MAX_DEPTH} levels)", file=fname)
        open_.add(id(node))
        total = 1
        for child in (node.values() if isinstance(node, dict) else node):
            total += size(child, depth + 1)
            if total > MAX_NODES:
                raise InputError(f"YAML aliases expand to more than {MAX_NODES:,} values (an alias bomb?)", file=fname)
        open_.discard(id(node))
        sizes[id(node)] = total
        return total

    size(data, 0)


def _expand_entry(entry: dict, defaults: dict, suite_id: str, fname: str, where: str,
                  room: int = MAX_SCENARIOS) -> list[Scenario]:
    """The scenarios of one entry (at most ``room``: the suite's scenarios left)."""
    body = {k: v for k, v in entry.items() if k not in SWEEP_KEYS}
    merged = merge_defaults(defaults, body)
    if "matrix" in entry and "sample" in entry:
        raise InputError("give matrix or sample, not both", file=fname, field=f"{where}.sample")
    limit = min(MAX_VARIANTS, room)
    if "matrix" in entry:
        variants = _matrix(entry["matrix"], fname, f"{where}.matrix", limit)
    elif "sample" in entry:
        variants = _sample(entry["sample"], fname, f"{where}.sample")
    else:
        variants = [{}]
    extra = _perturb_count(entry["perturb"], fname, f"{where}.perturb") if "perturb" in entry else 0
    sweeps = [k for k in SWEEP_KEYS if k in entry]
    _check_count(len(variants) * (1 + extra), limit, fname, f"{where}.{sweeps[-1]}" if sweeps else where)
    base_id = merged.get("id")
    if not isinstance(base_id, str) or not base_id:
        raise InputError("required: a non-empty id string" if base_id is None else f"must be a string (got {_show(base_id)})",
                         file=fname, field=f"{where}.id")
    own_params = merged.get("params", {})
    if not isinstance(own_params, dict):
        raise InputError(f"must be a mapping (got {_kind(own_params)})", file=fname, field=f"{where}.params")
    expanded: list[tuple[str, dict, dict]] = []
    sweep = "matrix" if "matrix" in entry else "sample" if "sample" in entry else None
    for k, params in enumerate(variants):
        data = copy.deepcopy(merged)
        for key, value in params.items():
            for p in key.split("|"):
                _set_path(data, p, value, fname, f"{where}.{'matrix' if 'matrix' in entry else 'sample'}.{key}")
        expanded.append((_format_id(base_id, params, sweep, k, fname, where), data, params))
    if "perturb" in entry:
        expanded = [v for item in expanded for v in _perturb(item, entry["perturb"], fname, f"{where}.perturb")]
    out = []
    for sid, data, params in expanded:
        data["id"], data["suite"] = sid, suite_id
        data["params"] = {**own_params,
                          **{p: _plain(v) for key, v in params.items() for p in key.split("|")}}
        out.append(_validate(data, fname, where, sid if len(expanded) > 1 else None))
    return out


def _check_count(count: int, limit: int, fname: str, where: str) -> None:
    if count > limit:
        cap = (f"one entry expands into at most {MAX_VARIANTS:,}" if limit == MAX_VARIANTS
               else f"a suite expands into at most {MAX_SCENARIOS:,}, {limit:,} are left")
        raise InputError(f"expands into {count:,} scenarios; {cap}", file=fname, field=where)


def _check_paths(spec: dict, fname: str, where: str) -> None:
    for p in spec:
        if not isinstance(p, str) or not p:
            raise InputError(f"a parameter path must be a non-empty string (got {_show(p)})", file=fname, field=where)


def _matrix(spec: Any, fname: str, where: str, limit: int = MAX_VARIANTS) -> list[dict]:
    if not isinstance(spec, dict) or not spec:
        raise InputError(f"must be a non-empty mapping of PATH: [values] (got {_kind(spec)})", file=fname, field=where)
    _check_paths(spec, fname, where)
    for p, values in spec.items():
        if not isinstance(values, list) or not values:
            raise InputError(f"must be a non-empty list of values (got {_kind(values)})", file=fname, field=f"{where}.{p}")
    keys = list(spec)
    _check_count(math.prod(len(spec[k]) for k in keys), limit, fname, where)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(spec[k] for k in keys))]


@dataclass(frozen=True)
class Range:
    """One axis of a ``sample`` block (and of a ``testbed search`` space): a dotted PATH (``|`` links several)
    with its values.

    :param path: the ``ranges`` key, e.g. ``ego.speed_kmh`` or ``ego.speed_kmh|actors.target.speed_kmh``
    :param kind: ``int`` (both bounds integers: integers drawn), ``float`` (drawn, rounded to 3 decimals) or
        ``choice`` (one of ``values``)
    :param values: ``(lo, hi)`` for ``int`` / ``float``, the choices for ``choice``
    """

    path: str
    kind: str
    values: tuple[Any, ...]

    @property
    def name(self) -> str:
        """The last name of the (first) path: ``actors.target.gap_m`` → ``gap_m``."""
        return _short(self.path)

    def draw(self, rng: np.random.Generator) -> Any:
        """One seeded draw (the ``sample`` sweep's rule)."""
        if self.kind == "choice":
            return self.values[int(rng.integers(len(self.values)))]
        if self.kind == "int":
            return int(rng.integers(self.values[0], self.values[1] + 1))
        return round(float(rng.uniform(self.values[0], self.values[1])), 3)


def parse_ranges(ranges: Any, fname: str, where: str) -> list[Range]:
    """Validate a ``ranges`` mapping ``{PATH: [lo, hi] | {choice: [...]}}`` (a ``sample`` block's, or a search
    space's) into its axes, in the file's order; every problem is an :class:`InputError` at ``where.PATH``."""
    if not isinstance(ranges, dict) or not ranges:
        raise InputError(f"must be a non-empty mapping of PATH: [lo, hi] | {{choice: [...]}} (got {_kind(ranges)})",
                         file=fname, field=where)
    _check_paths(ranges, fname, where)
    axes: list[Range] = []
    for p, r in ranges.items():
        f = f"{where}.{p}"
        if isinstance(r, dict) and set(r) == {"choice"} and isinstance(r["choice"], list) and r["choice"]:
            axes.append(Range(p, "choice", tuple(r["choice"])))
        elif (isinstance(r, list) and len(r) == 2 and all(_is_number(x) for x in r)):
            if not all(abs(x) <= SAMPLE_BOUND for x in r):  # (False for NaN)
                raise InputError(f"bounds must be finite numbers within ±{SAMPLE_BOUND:g} (got {_show(r)})",
                                 file=fname, field=f)
            if r[0] > r[1]:
                raise InputError(f"low must be <= high (got {_fmt(r[0])} > {_fmt(r[1])})", file=fname, field=f)
            axes.append(Range(p, "int" if all(isinstance(x, int) for x in r) else "float", tuple(r)))
        else:
            raise InputError(f"must be [lo, hi] or {{choice: [...]}} (got {_show(r)})", file=fname, field=f)
    return axes


def _sample(spec: Any, fname: str, where: str) -> list[dict]:
    if not isinstance(spec, dict):
        raise InputError(f"must be a mapping with n, seed, ranges (got {_kind(spec)})", file=fname, field=where)
    unknown = set(spec) - {"n", "seed", "ranges"}
    if unknown:
        raise InputError("unknown key", file=fname, field=f"{where}.{sorted(unknown)[0]}")
    n, seed, ranges = spec.get("n"), spec.get("seed", 0), spec.get("ranges")
    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= MAX_VARIANTS:
        raise InputError(f"must be an integer in 1..{MAX_VARIANTS} (got {_show(n)})", file=fname, field=f"{where}.n")
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed < 2**128:
        raise InputError(f"must be an integer in 0..2**128-1 (got {_show(seed)})", file=fname, field=f"{where}.seed")
    axes = parse_ranges(ranges, fname, f"{where}.ranges")
    rng = np.random.default_rng(seed)
    return [{axis.path: axis.draw(rng) for axis in axes} for _ in range(n)]


def with_params(scenario: Scenario, params: dict[str, Any], scenario_id: str, fname: str, where: str) -> Scenario:
    """``scenario`` with the values ``params`` gives by dotted PATH (``|`` links several, as in a sweep) set, under
    a new id, validated as a suite entry is (every problem an :class:`InputError` at ``where``); ``params`` are
    added to the scenario's own."""
    data = scenario.model_dump(mode="json", exclude_unset=True)  # as written: no defaults a check would see as given
    for key, value in params.items():
        for p in key.split("|"):
            _set_path(data, p, value, fname, f"{where}.{key}")
    data["id"] = scenario_id
    data["params"] = {**scenario.params, **{p: _plain(v) for key, v in params.items() for p in key.split("|")}}
    return _validate(data, fname, where, scenario_id)


def _perturb_count(spec: Any, fname: str, where: str) -> int:
    """The variants a ``perturb`` block adds to each nominal scenario (after checking its shape)."""
    if not isinstance(spec, dict) or not spec:
        raise InputError(f"must be a non-empty mapping of PATH: [deltas or values] (got {_kind(spec)})",
                         file=fname, field=where)
    _check_paths(spec, fname, where)
    for p, changes in spec.items():
        if not isinstance(changes, list) or not changes:
            raise InputError(f"must be a non-empty list (got {_kind(changes)})", file=fname, field=f"{where}.{p}")
    return sum(len(changes) for changes in spec.values())


def _perturb(item: tuple[str, dict, dict], spec: Any, fname: str, where: str) -> list[tuple[str, dict, dict]]:
    sid, data, params = item
    _perturb_count(spec, fname, where)
    out = [item]
    for p, changes in spec.items():
        f = f"{where}.{p}"
        try:
            nominal = _get_path(data, p, fname, f)
        except InputError:  # not written in the file: the model's default
            nominal = _get_path(_defaults_view(data, sid, fname, where), p, fname, f)
        for change in changes:
            variant = copy.deepcopy(data)
            if _is_number(change):
                if not _is_number(nominal) or not abs(nominal) <= SAMPLE_BOUND:
                    raise InputError(f"a numeric delta needs a finite numeric nominal value within ±{SAMPLE_BOUND:g} "
                                     f"(got {_show(nominal)})", file=fname, field=f)
                if not abs(change) <= SAMPLE_BOUND:
                    raise InputError(f"a delta must be a finite number within ±{SAMPLE_BOUND:g} (got {_fmt(change)})",
                                     file=fname, field=f)
                value = _plain(round(nominal + change, 6))
                label = f"{_short(p)}{'+' if change >= 0 else ''}{_fmt(change)}"
            else:
                value, label = change, f"{_short(p)}-{_fmt(change)}"
            _set_path(variant, p, value, fname, f)
            out.append((f"{sid}~{label}", variant, {**params, p: value, "perturb": label}))
    return out


def _defaults_view(data: dict, sid: str, fname: str, where: str) -> dict:
    """The entry as the validated model sees it, defaults filled in."""
    try:
        return Scenario.model_validate({**data, "id": sid}).model_dump(mode="json")
    except ValidationError as err:
        raise _input_error(err, fname, where.rsplit(".", 1)[0]) from None


def _format_id(template: str, params: dict, sweep: str | None, index: int, fname: str, where: str) -> str:
    """The id of one sweep variant: placeholders filled in; without placeholders a matrix appends its values,
    a sample its draw number."""
    names = _PLACEHOLDER.findall(template)
    if not names:
        if sweep == "matrix":
            return "-".join([template, *(_fmt(v) for v in params.values())])
        return f"{template}-{index:03d}" if sweep == "sample" else template

    def value_of(name: str) -> str:
        if name in params:
            return _fmt(params[name])
        matches = [p for p in params if _short(p) == name]
        if len(matches) != 1:
            known = ", ".join(params) or "none"
            why = "ambiguous" if matches else "unknown"
            raise InputError(f"{why} placeholder {{{name}}} (sweep parameters: {known})", file=fname, field=f"{where}.id")
        return _fmt(params[matches[0]])

    return _PLACEHOLDER.sub(lambda m: value_of(m.group(1)), template)


def param_label(params: dict[str, Any]) -> str:
    """An id fragment that states sweep values: ``NAMEVALUE`` per path (its last name), joined by ``-``
    (``speed_kmh62.5-surfaceice``); characters an id may not hold become ``_``."""
    text = "-".join(f"{_short(p)}{_fmt(_plain(v))}" for p, v in params.items())
    return re.sub(r"[^A-Za-z0-9_.+\-~]", "_", text)


# ------------------------------------------------------------------------------------------------ paths


def _split_path(p: str) -> list[str | int]:
    """``actors[0].events[1].do`` → ``["actors", 0, "events", 1, "do"]``."""
    parts: list[str | int] = []
    for token in str(p).split("."):
        m = _TOKEN.match(token)
        if not m:
            raise ValueError(token)
        parts.append(m.group(1))
        parts.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return parts


def _descend(node: Any, key: str | int, p: str, create: bool) -> Any:
    if isinstance(node, list):
        if isinstance(key, int):
            if key >= len(node):
                raise KeyError(f"index {key} out of range ({len(node)} items)")
            return node[key]
        for item in node:
            if isinstance(item, dict) and item.get("id") == key:
                return item
        raise KeyError(f"no item with id {key!r}")
    if isinstance(node, dict) and isinstance(key, str):
        if key not in node:
            if not create:
                raise KeyError(f"no key {key!r}")
            node[key] = {}
        return node[key]
    raise KeyError(f"cannot index {_kind(node)} with {key!r}")


def _get_path(data: dict, p: str, fname: str, where: str) -> Any:
    try:
        node: Any = data
        for key in _split_path(p):
            node = _descend(node, key, p, create=False)
        return node
    except (KeyError, ValueError) as err:
        raise InputError(f"no such parameter path {p!r} ({err.args[0]})", file=fname, field=where) from None


def _set_path(data: dict, p: str, value: Any, fname: str, where: str) -> None:
    try:
        parts = _split_path(p)
        node: Any = data
        for key in parts[:-1]:
            node = _descend(node, key, p, create=True)
        last = parts[-1]
        if isinstance(node, dict) and isinstance(last, str):
            node[last] = value
        elif isinstance(node, list) and isinstance(last, int) and last < len(node):
            node[last] = value
        else:
            raise KeyError(f"cannot set {last!r} on {_kind(node)}")
    except (KeyError, ValueError) as err:
        raise InputError(f"no such parameter path {p!r} ({err.args[0]})", file=fname, field=where) from None


def _short(p: str) -> str:
    """Last name of a (first) path: ``actors[0].lateral_m`` → ``lateral_m``."""
    return str(p).split("|")[0].split(".")[-1].split("[")[0]


def merge_defaults(defaults: dict, entry: dict) -> dict:
    """A scenario entry on top of the suite's ``defaults``: deep-merged, but a key of :data:`REPLACED_KEYS`
    that the entry gives replaces the default's value as a whole."""
    return deep_merge({k: v for k, v in defaults.items() if not (k in REPLACED_KEYS and k in entry)}, entry)


def deep_merge(base: dict, over: dict) -> dict:
    """``over`` on top of ``base``: mappings merge recursively, anything else (lists too) replaces."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else copy.deepcopy(v)
    return out


# ------------------------------------------------------------------------------------------- validation


def _validate(data: dict, fname: str, where: str, variant: str | None) -> Scenario:
    suffix = f" (in {variant})" if variant else ""
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as err:
        raise _input_error(err, fname, where, suffix) from None
    problem = check_scenario(scenario)
    if problem is not None:
        fld, reason = problem
        raise InputError(reason + suffix, file=fname, field=f"{where}.{fld}")
    return scenario


def check_scenario(sc: Scenario) -> tuple[str, str] | None:  # noqa: C901 - one flat list of independent checks
    """Checks that need more than one field: lanes, actor references, start overlap. Returns (field, reason)."""
    road = sc.road
    layout = build_road(road, np.random.default_rng(0))
    lane_ids = layout.lane_ids
    lane_text = f"lanes {lane_ids[0]}..{lane_ids[-1]}" if lane_ids else "no numbered lanes"
    ids = [a.id for a in sc.actors]
    for j, a in enumerate(sc.actors):
        if a.id == "ego" or ids.index(a.id) != j:
            return f"actors[{j}].id", f"duplicate actor id {a.id!r}" if a.id != "ego" else "'ego' is reserved"
    misplaced = (sorted({"distance_m", "turn", "turn_shape"} & sc.ego.model_fields_set)
                 if road.kind != "intersection" else [])
    if misplaced:  # (lane and x_m on an intersection are ignored: suite defaults often set them)
        return f"ego.{misplaced[0]}", f"only on an intersection road (got {road.kind})"
    ego_pose_at: Callable[[float], tuple[float, float, float]] | None = None
    if road.kind == "intersection":
        if sc.traffic.count:
            return "traffic.count", "background traffic needs a highway or merge road (got intersection)"
        try:
            ego_pose = layout.approach_pose(0, sc.ego.distance_m, DIMENSIONS[sc.ego.type].length_m)
        except ValueError as err:
            return "ego.distance_m", str(err)
        if sc.ego.turn_shape is not None:
            try:
                route = layout.add_turn_path(0, sc.ego.turn, sc.ego.turn_shape)
            except ValueError as err:
                return "ego.turn_shape", str(err)
            network, ego_xy = layout.network, np.array(ego_pose[0], dtype=float)
            ego_pose_at = lambda d: route_pose(network, route, ego_xy, d)  # noqa: E731 - one use, beside its data
            front_m = sc.ego.turn_shape.start_m - sc.ego.turn_shape.reference_m + DIMENSIONS[sc.ego.type].length_m / 2
            if sc.ego.distance_m < front_m - 1e-6:
                return "ego.distance_m", (f"starts in its turn: its front must be at least {front_m:.2f} m from the "
                                          "centre, where turn_shape begins (start_m)")
    else:
        if sc.ego.lane not in lane_ids:
            return "ego.lane", f"unknown lane {sc.ego.lane} (the road has {lane_text})"
        if layout.lane_at(sc.ego.lane, sc.ego.x_m) is None:
            return "ego.x_m", f"lane {sc.ego.lane} has no road at x={sc.ego.x_m:g} m"
        ego_pose = layout.pose_on_lane(sc.ego.lane, sc.ego.x_m)
        for lane in sc.traffic.lanes or []:
            if lane not in range(layout.lanes):
                return "traffic.lanes", f"unknown lane {lane} (the road has {lane_text})"
    v_ego = sc.ego.speed_kmh * KMH
    ego_dims = DIMENSIONS[sc.ego.type]
    ego_poly = _polygon(ego_pose[0], ego_pose[1], ego_dims.length_m, ego_dims.width_m)
    ego_geometry = {"ego_x_m": float(ego_pose[0][0]), "ego_y_m": float(ego_pose[0][1]),
                    "ego_heading_rad": float(ego_pose[1]), "ego_speed_ms": v_ego,
                    "ego_length_m": ego_dims.length_m, "ego_width_m": ego_dims.width_m}
    for j, a in enumerate(sc.actors):
        f = f"actors[{j}]"
        for suffix, _kind, _rgb in a.obstruction.parked() if a.obstruction is not None else []:
            if f"{a.id}-{suffix}" in ids:
                return f"{f}.obstruction", f"its parked vehicle's id {a.id}-{suffix} is another actor's"
        if a.path is not None and road.kind == "intersection" and sc.ego.turn != "straight" and ego_pose_at is None:
            return f"{f}.path", (f"crosses the way of an ego driving straight or along its turn_shape (got ego turn "
                                 f"{sc.ego.turn} on our arc)")
        if a.path is not None:
            problem = _check_path_actor(a, f, ego_geometry, ego_poly, ego_pose_at)
            if problem is not None:
                return problem
        elif a.moves_straight and road.kind == "intersection":
            return f"{f}.path", (f"a {a.type} at an intersection crosses the ego's way on a path (along a lane "
                                 "needs a highway or merge road)")
        elif road.kind == "intersection":
            if a.approach is None:
                return f"{f}.approach", "required on an intersection road (left | right | oncoming), with turn and distance_m"
            if a.sync is not None and sc.ego.turn != "straight":
                return f"{f}.sync", f"synchronises with an ego driving straight (got ego turn {sc.ego.turn})"
            distance_m = approach_distance_m(a, sc.ego, road.lane_width_m)
            try:
                pose = layout.approach_pose(APPROACH_CORNER[a.approach], distance_m, DIMENSIONS[a.type].length_m)
            except ValueError as err:
                if a.sync is None:
                    return f"{f}.distance_m", str(err)
                return f"{f}.sync", (f"places it {distance_m:.1f} m from the centre, but its start {err}; start the "
                                     "ego farther out (ego.distance_m) or change lead_s or the speeds")
            if a.obstruction is not None:
                start = approach_start(float(pose[0][0]), float(pose[0][1]), float(pose[1]),
                                       ego_x_m=ego_geometry["ego_x_m"], ego_y_m=ego_geometry["ego_y_m"],
                                       ego_heading_rad=ego_geometry["ego_heading_rad"])
                problem = _check_obstruction(a, f, start, APPROACH_SIDE[a.approach], ego_geometry, ego_poly)
                if problem is not None:
                    return problem
        else:
            if a.approach is not None:
                return f"{f}.approach", f"only on an intersection road (got {road.kind}); use lane and gap_m"
            if a.lane not in lane_ids:
                return f"{f}.lane", f"unknown lane {a.lane} (the road has {lane_text})"
            if a.oncoming and road.kind != "highway":
                return f"{f}.oncoming", f"an oncoming actor needs a highway road (got {road.kind})"
            if a.ttc_s is not None and a.oncoming and v_ego + a.speed_kmh * KMH <= 0:
                return f"{f}.ttc_s", "needs the ego or the oncoming actor moving"
            if a.ttc_s is not None and not a.oncoming and v_ego - a.speed_kmh * KMH <= 0:
                return f"{f}.ttc_s", (f"needs the ego faster than the actor (ego {sc.ego.speed_kmh:g} km/h, "
                                      f"actor {a.speed_kmh:g} km/h)")
            x = ego_pose[0][0] + start_offset_m(a, v_ego, ego_dims.length_m)
            if layout.lane_at(a.lane, x) is None:
                return f"{f}.{a.placement}", f"lane {a.lane} has no road at x={x:.1f} m"
            pose = layout.pose_on_lane(a.lane, x, lane_lateral_m(a, sc.ego.lane, road.lane_width_m, ego_dims.width_m))
        if a.path is None:
            dims = DIMENSIONS[a.body]
            if hw_utils.are_polygons_intersecting(ego_poly, _polygon(pose[0], pose[1], dims.length_m, dims.width_m),
                                                  np.zeros(2), np.zeros(2))[0]:
                centres_m = np.hypot(*(pose[0] - ego_pose[0]))
                return f"{f}.{a.placement}", (f"the actor overlaps the ego at start (centres {centres_m:.2f} m "
                                              "apart); move it along or across")
        for k, event in enumerate(a.events):
            ef = f"{f}.events[{k}]"
            ref = event.when.ref
            if ref != "ego" and (ref not in ids or ref == a.id):
                others = ", ".join(i for i in ids if i != a.id) or "none"
                return f"{ef}.when.ref", f"unknown actor {ref!r} (must be 'ego' or another actor: {others})"
            kind = event.do.kind
            if kind == "change_lane":
                if road.kind == "intersection":
                    return f"{ef}.do.change_lane", "lane changes need a highway or merge road"
                to_lane = event.do.change_lane.to_lane if event.do.change_lane is not None else None
                if to_lane not in lane_ids:
                    return f"{ef}.do.change_lane.to_lane", f"unknown lane {to_lane} (the road has {lane_text})"
            if kind == "set_speed" and (road.kind == "intersection" or a.path is not None):
                return f"{ef}.do.set_speed", ("a step change of speed is for road users along the road (at an "
                                              "intersection or on a path, use cross, brake or stop)")
            if kind == "cross" and road.kind != "intersection" and a.path is None:
                return f"{ef}.do.cross", f"cross needs an intersection road or a path (got {road.kind}, no path)"
            if a.type in VRU_TYPES and kind in ("change_lane", "signal"):
                return f"{ef}.do.{kind}", f"a {a.type} walks or rides straight: no {kind}"
    return None


def _check_path_actor(a: ActorConfig, f: str, ego_geometry: dict[str, float], ego_poly: np.ndarray,
                      ego_pose_at: Callable[[float], tuple[float, float, float]] | None = None) -> tuple[str, str] | None:
    """A path actor and its obstruction: neither on the ego at the start."""
    assert a.path is not None  # called for path actors
    dims = DIMENSIONS[a.body]
    start = path_start(a.path, a.speed_kmh * KMH, dims.length_m, dims.width_m, **ego_geometry, ego_pose_at=ego_pose_at)
    if start.ego_time_s < 0.0:
        return f"{f}.path.lead_s", (f"the ego would have passed the conflict point {-start.ego_time_s:.2f} s before the "
                                    "episode starts; make lead_s larger")
    if hw_utils.are_polygons_intersecting(ego_poly, _polygon(np.array([start.x_m, start.y_m]), start.heading_rad,
                                                             dims.length_m, dims.width_m), np.zeros(2), np.zeros(2))[0]:
        centres_m = math.hypot(start.x_m - ego_geometry["ego_x_m"], start.y_m - ego_geometry["ego_y_m"])
        return f"{f}.path", (f"starts on the ego (centres {centres_m:.2f} m apart); make the conflict later "
                             "(path.start_m, path.delay_s)")
    return _check_obstruction(a, f, start, a.path.side, ego_geometry, ego_poly) if a.obstruction is not None else None


def _check_obstruction(a: ActorConfig, f: str, start: PathStart, side: str, ego_geometry: dict[str, float],
                       ego_poly: np.ndarray) -> tuple[str, str] | None:
    """A crossing actor's parked vehicles: none on the ego at the start."""
    assert a.obstruction is not None  # called for actors with an obstruction
    dims = DIMENSIONS[a.body]
    poses = obstruction_poses(start, side, a.obstruction, dims.length_m, dims.width_m, **ego_geometry)
    fields = ["obstruction"] + ["obstruction" + ".behind" * k for k in range(1, len(poses))]
    for name, (kind, x, y, heading) in zip(fields, poses):
        d = DIMENSIONS[kind]
        if hw_utils.are_polygons_intersecting(ego_poly, _polygon(np.array([x, y]), heading, d.length_m, d.width_m),
                                              np.zeros(2), np.zeros(2))[0]:
            centres_m = math.hypot(x - ego_geometry["ego_x_m"], y - ego_geometry["ego_y_m"])
            return f"{f}.{name}", (f"starts on the ego (centres {centres_m:.2f} m apart); make the conflict later "
                                   "(path.start_m, path.delay_s) or the gap larger")
    return None


def _polygon(position: np.ndarray, heading: float, length: float, width: float) -> np.ndarray:
    c, s = math.cos(heading), math.sin(heading)
    corners = np.array([[-length / 2, -width / 2], [-length / 2, width / 2], [length / 2, width / 2], [length / 2, -width / 2]])
    pts = corners @ np.array([[c, s], [-s, c]]) + position
    return np.vstack([pts, pts[:1]])


_MESSAGES = {
    "greater_than_equal": lambda e: f"must be >= {_fmt(e['ctx']['ge'])} (got {_fmt(e['input'])})",
    "greater_than": lambda e: f"must be > {_fmt(e['ctx']['gt'])} (got {_fmt(e['input'])})",
    "less_than_equal": lambda e: f"must be <= {_fmt(e['ctx']['le'])} (got {_fmt(e['input'])})",
    "less_than": lambda e: f"must be < {_fmt(e['ctx']['lt'])} (got {_fmt(e['input'])})",
    "extra_forbidden": lambda e: "unknown key",
    "missing": lambda e: "required",
    "literal_error": lambda e: f"must be one of {e['ctx']['expected']} (got {_show(e['input'])})",
    "string_pattern_mismatch": lambda e: f"may only contain letters, digits and _ . - + ~ (got {_show(e['input'])})",
    "finite_number": lambda e: f"must be a finite number (got {_fmt(e['input'])})",
}


def _input_error(err: ValidationError, fname: str, where: str, suffix: str = "") -> InputError:
    """The first pydantic error as one ``FILE: FIELD: REASON`` line."""
    e = err.errors(include_url=False)[0]
    loc = [str(x) if not isinstance(x, int) else x for x in e["loc"]]
    kind = e["type"]
    if kind in _MESSAGES:
        reason = _MESSAGES[kind](e)
    elif kind == "value_error":
        reason = str(e["ctx"]["error"]) if "ctx" in e else e["msg"]
        m = re.match(r"^([a-z_][a-z0-9_.]*): (.*)$", reason, re.S)
        if m:
            loc.append(m.group(1))
            reason = m.group(2)
    elif kind.endswith(("_parsing", "_type")) or kind == "int_from_float":
        expected = kind.split("_")[0].replace("int", "an integer").replace("float", "a number").replace(
            "bool", "true or false").replace("string", "a string").replace("dict", "a mapping").replace(
            "model", "a mapping").replace("list", "a list").replace("tuple", "a list")
        reason = f"must be {expected} (got {_show(e['input'])})"
    else:
        reason = e["msg"][0].lower() + e["msg"][1:]
    path = where
    for x in loc:
        path += f"[{x}]" if isinstance(x, int) else (f".{x}" if path else x)
    return InputError(reason + suffix, file=fname, field=path or None)


# --------------------------------------------------------------------------------------------- formatting


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _plain(v: Any) -> Any:
    """Integral floats as ints (ids and params read ``50``, not ``50.0``)."""
    if isinstance(v, float) and v.is_integer():
        return int(v)
    return v


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, int):
        return str(v) if abs(v) < 10**15 else _show(v)
    return _show(v) if isinstance(v, (dict, list)) else str(v)


_SHOWN = reprlib.Repr()
_SHOWN.maxlevel, _SHOWN.maxlist, _SHOWN.maxdict, _SHOWN.maxstring, _SHOWN.maxlong, _SHOWN.maxother = 2, 4, 4, 60, 20, 60


def _show(x: Any) -> str:
    """A short ``repr`` of user input for a message (bounded however large or deep the value)."""
    return _SHOWN.repr(x)


def _kind(x: Any) -> str:
    return {dict: "a mapping", list: "a list", str: "a string", type(None): "nothing"}.get(type(x), type(x).__name__)


# ------------------------------------------------------------------------------------------------ schema


def suite_json_schema() -> dict:
    """JSON Schema of a suite file, generated from the models (published as ``scenarios/schema.json``).

    Fields a scenario needs may come from ``defaults``, so nested objects list no required keys; the loader
    checks completeness after the merge.
    """
    entry = _strip_required(Scenario.model_json_schema())
    defs = entry.pop("$defs", {})
    props = {k: v for k, v in entry["properties"].items() if k not in ("suite", "params")}
    defaults = {"type": "object", "title": "ScenarioDefaults", "additionalProperties": False,
                "description": ("Deep-merged under every scenario entry (mappings merge, lists replace); an "
                               "entry's own expect replaces the default expect as a whole."),
                "properties": {k: v for k, v in props.items() if k != "id"}}
    sweeps = {
        "matrix": {"type": "object", "minProperties": 1, "additionalProperties": {"type": "array", "minItems": 1},
                   "description": "Grid over dotted parameter paths (PATH or PATH|PATH: [values])."},
        "sample": {"type": "object", "additionalProperties": False, "required": ["n", "ranges"],
                   "description": "N seeded random draws: PATH: [lo, hi] or {choice: [...]}.",
                   "properties": {"n": {"type": "integer", "minimum": 1, "maximum": 10000},
                                  "seed": {"type": "integer", "minimum": 0},
                                  "ranges": {"type": "object", "minProperties": 1}}},
        "perturb": {"type": "object", "minProperties": 1, "additionalProperties": {"type": "array", "minItems": 1},
                    "description": "One-at-a-time robustness variants: numeric deltas or replacement values."},
    }
    entry_schema = {"type": "object", "title": "ScenarioEntry", "additionalProperties": False,
                    "description": entry.get("description", ""), "properties": {**props, **sweeps}}
    schema = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "Anticipation Testbed suite file",
        "type": "object",
        "additionalProperties": False,
        "required": ["suite", "scenarios"],
        "properties": {
            "suite": SuiteFile.model_json_schema()["properties"]["suite"],
            "description": {"type": "string"},
            "defaults": {"$ref": "#/$defs/ScenarioDefaults"},
            "scenarios": {"type": "array", "minItems": 1, "items": {"$ref": "#/$defs/ScenarioEntry"}},
        },
        "$defs": {**defs, "ScenarioEntry": entry_schema, "ScenarioDefaults": defaults},
    }
    return schema


def _strip_required(node: Any) -> Any:
    """A copy of a pydantic-generated schema without ``required`` lists."""
    if isinstance(node, dict):
        return {k: _strip_required(v) for k, v in node.items() if not (k == "required" and isinstance(v, list))}
    if isinstance(node, list):
        return [_strip_required(v) for v in node]
    return node
