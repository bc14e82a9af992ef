"""Falsification search: where in a scenario's parameter space does an anticipator + policy fail?

A regression suite checks the points someone wrote down; :func:`run_search` looks for the ones nobody did. It
takes one scenario of a suite, a *space* (a YAML file ``ranges: {PATH: [lo, hi] | {choice: [...]}}``, the
``sample`` sweep's grammar, parsed by :func:`envs.suite.parse_ranges`) and a budget of episodes, and lets an
optuna sampler (seeded TPE, CMA-ES, or uniform random) minimise the closed-loop :func:`robustness` of the
episode. Each batch of ``batch`` asked trials becomes an in-memory suite of scenarios (:func:`envs.suite.with_params`)
run by the runner exactly as ``testbed run`` runs one (:func:`testbed.runner.plan_run`, :func:`testbed.runner.run_plan`
through :func:`testbed.pool.run_pool`; ``DIR/runs/bNNNNN/``), then told to the study.

Files under the search folder ``DIR`` (all written atomically, after every batch):

* ``study.sqlite3`` — the optuna study; a search started again on the same ``DIR`` with the same scenario, space,
  specs, sampler, objective, seed and batch continues it (asked but unfinished trials are evaluated first); another search
  there is refused (exit 2);
* ``search.json`` — the search's identity and every trial (``trials.csv`` the same as a table);
* ``found.yaml`` — the failing points as a suite of ready entries (ids stating their parameters) whose
  expectations the failure breaks, so ``testbed run DIR/found.yaml`` with the same specs reproduces it;
* ``search.html`` with ``map-X-Y.png`` — safety maps (:func:`safety_map`) for pairs of parameters.

Determinism: the sampler is re-seeded per batch from ``seed`` and the batch's first trial number, and a batch is
asked as a whole before any of it runs, so the trials depend on ``seed`` and ``batch``, never on ``workers``.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import itertools
import json
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from envs.errors import InputError
from envs.scenario import G_MS2, Scenario
from envs.suite import Range, Suite, load_suite, param_label, parse_ranges, read_yaml, with_params
from testbed.pool import Executor
from testbed.results import atomic_write, dumps
from testbed.runner import RunConfig, plan_run, run_identity, run_plan
from testbed.scoring import FMVSS127_FALSE_ACTIVATION_G, EpisodeResult

SAMPLERS = ("tpe", "cmaes", "random")
"""The optuna samplers ``--sampler`` names."""
OBJECTIVES = ("failure", "boundary")
"""What ``--objective`` minimises: the :func:`robustness` itself (``failure``: find failures, the worst first) or
its magnitude (``boundary``: points where pass turns into failure, which is what a safety map needs)."""
STUDY_FILE = "study.sqlite3"
SEARCH_FILE = "search.json"
TRIALS_CSV = "trials.csv"
FOUND_FILE = "found.yaml"
REPORT_FILE = "search.html"
GAP_CAP_M = 50.0
"""The robustness of an avoided crash saturates at this minimum gap [m] (a lead never in path counts as this)."""
CONTACT_FLOOR_MS = 0.01
"""A contact is at least this far below zero [m/s], so that a touching contact (0 m/s) is negative too."""
FAILURES = ("collision", "false_activation")
"""Failure kinds: a contact in the intervention run, or braking for nothing in a baseline-safe episode."""
MAP_CLASSES = ("pass", "collision", "false_activation")
"""Classes of a safety map: no failure, then the :data:`FAILURES`."""


# ------------------------------------------------------------------------------------------ the objective


def failure(entry: Mapping[str, Any]) -> str | None:
    """The failure of one scored episode (a ``results.json`` entry): ``collision`` when the intervention run hit
    anything, ``false_activation`` when the baseline was safe and the intervention added a peak deceleration at or
    above the FMVSS 127 limit (0.25 g), else None (the episode passed)."""
    if entry["collision"]:
        return "collision"
    if not entry["baseline"]["collision"] and (entry.get("false_activation_g") or 0.0) >= FMVSS127_FALSE_ACTIVATION_G:
        return "false_activation"
    return None


def robustness(entry: Mapping[str, Any]) -> float:
    """The robustness ρ of one scored episode: negative exactly on a :func:`failure`, growing with the margin.

    * contact (a failure): ``ρ = -max(v_rel, 0.01)`` with ``v_rel`` the relative impact speed [m/s]
      (``impact_speed_ms``, the norm of the velocity difference at first contact);
    * no contact, the baseline collided (a crash avoided): ``ρ = min(gap_min, 50)``, the smallest bumper gap to the
      in-path lead over the run [m] (:data:`GAP_CAP_M`);
    * no contact, the baseline was safe (a look-alike): ``ρ = g (0.25 - a_fa / g)``, the deceleration left below the
      FMVSS 127 false-activation limit [m/s²], ``a_fa`` the peak deceleration the intervention added
      (``false_activation_g``); at or past the limit it is a failure, ``ρ = min(that, -0.01)``.

    So a crash just avoided (gap → 0) and one just not (v_rel → 0) meet at ρ = 0 from either side, which is the
    boundary the search looks for; the units differ by case (m, m/s, m/s²), the sign never lies.
    """
    if entry["collision"]:
        return -max(float(entry["impact_speed_ms"] or 0.0), CONTACT_FLOOR_MS)
    if entry["baseline"]["collision"]:
        gap = entry.get("min_gap_m")
        return GAP_CAP_M if gap is None else min(float(gap), GAP_CAP_M)
    margin = G_MS2 * (FMVSS127_FALSE_ACTIVATION_G - float(entry.get("false_activation_g") or 0.0))
    return margin if margin > 0.0 else min(margin, -CONTACT_FLOOR_MS)


# ------------------------------------------------------------------------------------------------ the space


@dataclass(frozen=True)
class Space:
    """A search space: the axes of a SPACE file (``ranges:`` in the ``sample`` grammar).

    :param file: the SPACE file, for messages
    :param axes: one :class:`envs.suite.Range` per ``ranges`` key, in the file's order
    """

    file: str
    axes: tuple[Range, ...]

    def axis(self, name: str) -> Range:
        """The axis a path or its last name names (InputError at ``--map`` otherwise)."""
        found = [a for a in self.axes if name in (a.path, a.name)]
        if len(found) != 1:
            names = ", ".join(a.name for a in self.axes)
            raise InputError(f"{'ambiguous' if found else 'unknown'} parameter {name!r} (the space has {names})",
                             file="--map")
        return found[0]

    def identity(self) -> list[dict[str, Any]]:
        """The axes as plain data (part of a search's identity)."""
        return [{"path": a.path, "kind": a.kind, "values": list(a.values)} for a in self.axes]


def load_space(path: str | Path) -> Space:
    """Read and validate a SPACE file: a mapping with ``ranges`` (and an optional ``description``)."""
    fname = str(path)
    data = read_yaml(path)
    if not isinstance(data, dict) or "ranges" not in data:
        raise InputError("must be a mapping with ranges: {PATH: [lo, hi] | {choice: [...]}}", file=fname)
    unknown = sorted(set(data) - {"ranges", "description"})
    if unknown:
        raise InputError("unknown key", file=fname, field=unknown[0])
    axes = parse_ranges(data["ranges"], fname, "ranges")
    for axis in axes:
        if axis.kind == "choice" and not all(isinstance(v, (str, int, float, bool)) for v in axis.values):
            raise InputError("search choices must be numbers, strings or booleans", file=fname,
                             field=f"ranges.{axis.path}")
    return Space(fname, tuple(axes))


def point_scenario(base: Scenario, space: Space, params: Mapping[str, Any]) -> Scenario:
    """The scenario at one point of the space: ``base`` with ``params`` set, its id ``BASE-NAMEVALUE-...``."""
    return with_params(base, dict(params), f"{base.id}-{param_label(dict(params))}"[:200], space.file, "ranges")


def check_space(base: Scenario, space: Space) -> None:
    """Fail fast: the scenario is valid at both ends of every axis (an unknown path, a value the scenario refuses)."""
    for axis in space.axes:
        for value in ([axis.values[0], axis.values[-1]]):
            point_scenario(base, space, {axis.path: value})


# ------------------------------------------------------------------------------------------------ a search


@dataclass(frozen=True)
class SearchConfig:
    """What a search is: the same config gives the same trials.

    :param suite: the suite file holding the scenario
    :param scenario_id: the scenario searched around (an expanded id, as ``testbed scenarios list`` prints)
    :param space: the SPACE file
    :param run: policy, anticipator, driver (the episodes' :class:`testbed.runner.RunConfig`)
    :param sampler: ``tpe`` | ``cmaes`` | ``random`` (:data:`SAMPLERS`)
    :param seed: the sampler's seed
    :param batch: trials asked at once and run together on the workers (shapes the search; ``workers`` does not)
    :param objective: ``failure`` | ``boundary`` (:data:`OBJECTIVES`)
    """

    suite: Path
    scenario_id: str
    space: Path
    run: RunConfig = field(default_factory=RunConfig)
    sampler: str = "tpe"
    seed: int = 0
    batch: int = 8
    objective: str = "failure"


@dataclass
class SearchState:
    """A loaded search: its scenario, space, identity and the trials so far (``search.json``'s ``trials``)."""

    base: Scenario
    suite: Suite
    space: Space
    identity: dict[str, Any]
    trials: list[dict[str, Any]]


def prepare_search(config: SearchConfig) -> SearchState:
    """Load and check everything before any episode runs: suite, scenario, space, specs, sampler, batch."""
    if config.sampler not in SAMPLERS:
        raise InputError(f"unknown sampler {config.sampler!r}; expected {', '.join(SAMPLERS)}", file="--sampler")
    if config.batch < 1:
        raise InputError(f"must be >= 1 (got {config.batch})", file="--batch")
    if config.objective not in OBJECTIVES:
        raise InputError(f"unknown objective {config.objective!r}; expected {' or '.join(OBJECTIVES)}",
                         file="--objective")
    suite = load_suite(config.suite)
    base = suite.get(config.scenario_id)
    space = load_space(config.space)
    check_space(base, space)
    probe = Suite(suite.suite, suite.description, suite.path, [base])
    plan = plan_run([probe], config.run)  # bad specs or frame rates: exit 2 here
    run = run_identity([probe], plan.jobs, config.run)
    identity = {"suite": suite.suite, "suite_file": str(config.suite), "scenario_id": base.id,
                "scenario_hash": base.content_hash(), "space": space.identity(), "policy": config.run.policy,
                "anticipator": config.run.anticipator, "driver": config.run.driver,
                "files_sha256": run["files_sha256"], "sampler": config.sampler, "seed": config.seed,
                "batch": config.batch}
    if config.objective != "failure":  # the default leaves the identity of searches made before it existed alone
        identity["objective"] = config.objective
    return SearchState(base, suite, space, identity, [])


def _sampler(name: str, seed: int, batch: int, failures: int = 0) -> Any:
    """The seeded sampler. TPE samples at random until it has ``n_startup_trials`` results; with trials asked a
    batch at a time, optuna's default of 10 makes the first two batches of 8 random, so it starts on one batch.

    TPE splits the trials into a "good" group, whose density l(x) it samples from, and the rest, g(x), and asks
    where l/g is largest. optuna's default good group is the best 10 %; for falsification the good group is every
    failure found so far (``failures``; at least the best 10 %), so l/g estimates where a failure is likely, not
    where the single worst one lies (chosen on a development space of another scenario,
    ``bench/spaces/dev-ccrs.yaml`` against ``ttc-aeb``, seeds 1–4, 96 trials: 95 failures per 100 against 84 with
    the default split). optuna deprecated ``gamma`` in 4.9 (removal planned for 6.0); ``constraints.txt`` pins 5.0,
    and the deprecation warning is not the user's concern."""
    import optuna  # the search's own dependency (extra 'search'): loaded when a search runs

    seed %= 2**32
    with warnings.catch_warnings():  # multivariate TPE and CMA-ES with_margin are flagged experimental
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        warnings.filterwarnings("ignore", message="`gamma` has been deprecated", category=FutureWarning)
        if name == "tpe":
            return optuna.samplers.TPESampler(seed=seed, multivariate=True, constant_liar=True,
                                              n_startup_trials=max(int(batch), 1), gamma=_good_group(failures))
        if name == "cmaes":
            return optuna.samplers.CmaEsSampler(seed=seed, with_margin=True, warn_independent_sampling=False,
                                                independent_sampler=optuna.samplers.RandomSampler(seed=seed))
        return optuna.samplers.RandomSampler(seed=seed)


def _good_group(failures: int) -> Callable[[int], int]:
    """TPE's ``gamma``: of ``n`` trials, the ``failures`` best are good (at least 10 %, at most all but one)."""
    def gamma(n: int) -> int:
        return min(max(math.ceil(0.1 * n), failures), max(n - 1, 1))
    return gamma


def _suggest(trial: Any, axis: Range) -> Any:
    if axis.kind == "choice":
        return trial.suggest_categorical(axis.path, list(axis.values))
    if axis.kind == "int":
        return trial.suggest_int(axis.path, axis.values[0], axis.values[1])
    return round(trial.suggest_float(axis.path, float(axis.values[0]), float(axis.values[1])), 3)


def open_study(out: Path, identity: dict[str, Any]) -> Any:
    """The study under ``out`` (created, or loaded when it holds this identity; another is an InputError)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out.mkdir(parents=True, exist_ok=True)
    path = out / STUDY_FILE
    storage = f"sqlite:///{path}"
    existed = path.exists()
    study = optuna.create_study(storage=storage, study_name="search", direction="minimize", load_if_exists=True,
                                sampler=_sampler(identity["sampler"], identity["seed"], identity["batch"]))
    held = study.user_attrs.get("identity")
    if existed and held is not None and held != json.loads(dumps(identity)):
        differ = sorted(k for k in set(held) | set(identity) if held.get(k) != json.loads(dumps(identity)).get(k))
        raise InputError(f"holds a search of another scenario, space or specs (differs in {', '.join(differ)}); "
                         "use another --out", file=str(path), field="identity")
    if held is None:
        study.set_user_attr("identity", json.loads(dumps(identity)))
    return study


def start_search(config: SearchConfig, out: str | Path) -> tuple[SearchState, Any]:
    """Check a search before any episode runs (:func:`prepare_search`) and open its study under ``out`` (another
    search there is refused); the state holds the trials already finished there."""
    try:
        from optuna.trial import TrialState
    except ImportError:  # the extra is not installed: say how to get it, not a traceback
        raise InputError("needs optuna: pip install -c constraints.txt -e '.[search]' (make venv does)",
                         file="testbed search") from None

    out = Path(out)
    state = prepare_search(config)
    study = open_study(out, state.identity)
    known = _load_records(out)
    finished = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.FAIL))
    state.trials = [known[t.number] for t in finished if t.number in known]
    return state, study


def run_search(config: SearchConfig, budget: int, out: str | Path, *, workers: int = 1,
               executor: Executor | None = None, on_result: Callable[[EpisodeResult], None] | None = None,
               on_batch: Callable[[list[dict[str, Any]]], None] | None = None,
               started: tuple[SearchState, Any] | None = None,
               maps: Sequence[tuple[str, str]] | None = None) -> SearchState:
    """Search until the study holds ``budget`` finished trials (a resumed search continues its study); write
    ``search.json``, ``trials.csv``, ``found.yaml`` after every batch and ``search.html`` at the end.

    :param budget: total trials (episodes per trial: the scenario's ``trials``)
    :param workers: processes the runner uses (results identical for any number)
    :param executor: where the episodes run (:func:`testbed.pool.make_executor`, e.g. Ray); default the local pool
    :param on_result: called after each finished episode (a progress bar)
    :param on_batch: called with the trial records of each finished batch
    :param started: what :func:`start_search` returned for this config and ``out`` (else it is called here)
    :param maps: the parameter pairs of the report's safety maps (default: every pair)
    """
    import optuna
    from optuna.trial import TrialState

    if budget < 1:
        raise InputError(f"must be >= 1 (got {budget})", file="--budget")
    out = Path(out)
    state, study = started or start_search(config, out)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        # asked but never told (an interrupted batch): evaluated first, with the parameters they were given
        running = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
        stale = [(t.number, t.user_attrs["params"]) for t in running if "params" in t.user_attrs]
        for t in running:
            if "params" not in t.user_attrs:  # interrupted between ask and its parameters: nothing to evaluate
                study.tell(t.number, state=TrialState.FAIL, skip_if_finished=True)
        while True:
            batch = stale
            stale = []
            if not batch:
                left = budget - len(state.trials)
                if left <= 0:
                    break
                first = len(study.trials)
                failures = sum(1 for r in state.trials if r.get("failure")) if config.objective == "failure" else 0
                study.sampler = _sampler(config.sampler, config.seed * 1_000_003 + first, config.batch, failures)
                for _ in range(min(config.batch, left)):
                    trial = study.ask()
                    params = {axis.path: _suggest(trial, axis) for axis in state.space.axes}
                    trial.set_user_attr("params", params)
                    batch.append((trial.number, params))
            records = evaluate_points(state, [p for _, p in batch], config.run, out / "runs" / f"b{batch[0][0]:05d}",
                                      workers=workers, executor=executor, on_result=on_result,
                                      cache=known_points(state.trials))
            numbered = [{"number": number, **record} for (number, _), record in zip(batch, records)]
            state.trials = sorted([*state.trials, *numbered], key=lambda r: r["number"])
            write_search(out, state, config.run)  # before telling: a trial told is always on disk
            for record in numbered:
                if record["status"] == "ok":
                    study.tell(record["number"], objective_value(record["robustness"], config.objective),
                               skip_if_finished=True)
                else:
                    study.tell(record["number"], state=TrialState.FAIL, skip_if_finished=True)
            if on_batch:
                on_batch(records)
    write_report(out, state, maps)
    return state


def objective_value(robustness_value: float, objective: str) -> float:
    """What the study minimises for a trial of this robustness: itself (``failure``) or its magnitude
    (``boundary``: 0 where the episode is on the edge between passing and failing)."""
    return abs(robustness_value) if objective == "boundary" else robustness_value


def known_points(records: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Finished trials by scenario id (a point asked again is not simulated again)."""
    return {r["scenario_id"]: dict(r) for r in records if r["status"] == "ok"}


def evaluate_points(state: SearchState, points: Sequence[Mapping[str, Any]], run: RunConfig, out: Path, *,
                    workers: int = 1, executor: Executor | None = None,
                    on_result: Callable[[EpisodeResult], None] | None = None,
                    cache: Mapping[str, Mapping[str, Any]] | None = None) -> list[dict[str, Any]]:
    """Run the scenarios at ``points`` (each once, however often it repeats) as one in-memory suite through the
    runner (``out``: its run folder) and score them: one record per point, in order. A point of ``cache`` (by
    scenario id) is taken from there. A point the scenario refuses (a combination of values no single axis end
    shows, e.g. a target placed at a TTC it is faster than the ego for) is not run: its record has status
    ``invalid`` and the scenario's reason, and the search goes on."""
    scenarios = [_valid_point(state, p) for p in points]
    todo = list({s.id: s for s in scenarios if isinstance(s, Scenario) and s.id not in (cache or {})}.values())
    found: dict[str, dict[str, Any]] = {k: dict(v) for k, v in (cache or {}).items()}
    if todo:
        suite = Suite(state.suite.suite, state.suite.description, state.suite.path, todo)
        doc = run_plan(plan_run([suite], run), out, workers=workers, on_result=on_result, executor=executor)
        by_id: dict[str, list[EpisodeResult]] = {}
        for entry in doc["episodes"]:
            by_id.setdefault(entry["scenario_id"], []).append(entry)
        for scenario in todo:
            found[scenario.id] = score_point(scenario, by_id[scenario.id])
    records = []
    for point, params in zip(scenarios, points):
        if isinstance(point, Scenario):
            record = {k: v for k, v in found[point.id].items() if k != "number"}
        else:
            record = {"scenario_id": None, "simulation_hash": None, "status": "invalid", "robustness": None,
                      "failure": None, "outcome": None, "error": point}
        records.append({**record, "params": dict(params)})
    return records


def _valid_point(state: SearchState, params: Mapping[str, Any]) -> Scenario | str:
    """The scenario at ``params``, or the one-line reason the scenario refuses it."""
    try:
        return point_scenario(state.base, state.space, params)
    except InputError as err:
        return str(err)


def score_point(scenario: Scenario, episodes: Sequence[EpisodeResult]) -> dict[str, Any]:
    """One point's record from its episodes (one per trial of the scenario): the worst episode's robustness and
    failure; ``status`` error when any episode errored."""
    errors = [e for e in episodes if e.get("status") != "ok"]
    record: dict[str, Any] = {"scenario_id": scenario.id, "simulation_hash": scenario.simulation_hash(),
                              "params": {}, "status": "error" if errors else "ok"}
    if errors:
        record.update({"robustness": None, "failure": None, "outcome": None, "error": errors[0].get("error")})
        return record
    worst = min(episodes, key=robustness)
    record.update({"robustness": robustness(worst), "failure": failure(worst), "outcome": worst["outcome"],
                   "episode_id": worst["episode_id"], "baseline_collision": worst["baseline"]["collision"],
                   "min_gap_m": worst["min_gap_m"], "impact_speed_ms": worst["impact_speed_ms"],
                   "false_activation_g": worst["false_activation_g"], "error": None})
    return record


# ------------------------------------------------------------------------------------------------- outputs


def _load_records(out: Path) -> dict[int, dict[str, Any]]:
    path = out / SEARCH_FILE
    if not path.exists():
        return {}
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        return {int(r["number"]): r for r in doc["trials"]}
    except (ValueError, KeyError, TypeError) as err:
        raise InputError(f"unreadable search file ({err})", file=str(path)) from None


def write_search(out: Path, state: SearchState, run: RunConfig) -> None:
    """``search.json`` (identity, summary, trials), ``trials.csv`` and ``found.yaml``, each atomically."""
    failing = [r for r in state.trials if r.get("failure")]
    summary = {"trials": len(state.trials), "failures": len(failing),
               "failures_per_100": round(100.0 * len(failing) / len(state.trials), 2) if state.trials else None,
               "by_failure": {k: sum(r.get("failure") == k for r in state.trials) for k in FAILURES},
               "invalid": sum(r["status"] == "invalid" for r in state.trials),
               "min_robustness": min((r["robustness"] for r in state.trials if r["robustness"] is not None), default=None)}
    atomic_write(out / SEARCH_FILE, dumps({"identity": state.identity, "summary": summary,
                                           "trials": state.trials}).encode())
    buf = io.StringIO()
    paths = [a.path for a in state.space.axes]
    writer = csv.writer(buf, lineterminator="\n")
    columns = ["number", "scenario_id", "status", "failure", "outcome", "robustness", "min_gap_m", "impact_speed_ms",
               "false_activation_g"]
    writer.writerow(columns + paths)
    for r in state.trials:
        writer.writerow([_cell(r.get(c)) for c in columns] + [_cell(r["params"].get(p)) for p in paths])
    atomic_write(out / TRIALS_CSV, buf.getvalue().encode())
    atomic_write(out / FOUND_FILE, found_yaml(state, run).encode())


def _cell(v: Any) -> str:
    if v is None:
        return ""
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def found_entry(state: SearchState, record: Mapping[str, Any], run: RunConfig) -> dict[str, Any]:
    """A failing point as a ready suite entry: the scenario at the point (id stating its parameters), with the
    expectations its failure breaks (``collision: false``, or a false activation below 0.25 g) and its observed
    baseline."""
    scenario = point_scenario(state.base, state.space, record["params"])
    data = scenario.model_dump(mode="json", exclude_unset=True, exclude={"suite", "expect"})
    expect = {k: v for k, v in state.base.expect.model_dump(mode="json", exclude_none=True).items()
              if k in ("ncap",)}
    expect["baseline"] = "collision" if record["baseline_collision"] else "safe"
    if record["failure"] == "collision":
        expect["collision"] = False
    else:
        expect["false_activation_g"] = {"max": FMVSS127_FALSE_ACTIVATION_G}
    what = (f"impact at {record['impact_speed_ms']:.2f} m/s" if record["failure"] == "collision"
            else f"false activation {record['false_activation_g']:.2f} g")
    data["description"] = (f"found by testbed search: {run.policy} @ {run.anticipator} fails here ({what}, "
                           f"robustness {record['robustness']:.3g})")
    data["expect"] = expect
    return data


def found_yaml(state: SearchState, run: RunConfig) -> str:
    """``found.yaml``: every distinct failing point, worst first, as a suite (``testbed scenarios validate`` reads
    it; ``testbed run`` with the search's specs fails on each entry)."""
    seen: set[str] = set()
    entries = []
    for record in sorted((r for r in state.trials if r.get("failure")), key=lambda r: (r["robustness"], r["number"])):
        if record["scenario_id"] not in seen:
            seen.add(record["scenario_id"])
            entries.append(found_entry(state, record, run))
    doc = {"suite": f"{state.base.suite}-found"[:100],
           "description": (f"Failures of {run.policy} @ {run.anticipator} found by testbed search around "
                           f"{state.suite.suite}/{state.base.id} (space {state.space.file})."),
           "scenarios": entries}
    header = "# written by testbed search; paste entries into a regression suite\n"
    if not entries:
        return header + "# no failure found yet\n"
    return header + yaml.safe_dump(doc, sort_keys=False, width=120)


# ----------------------------------------------------------------------------------------------- safety map


@dataclass(frozen=True)
class SafetyMap:
    """A two-parameter safety map estimated from evaluated points (:func:`safety_map`).

    :param x: the horizontal axis; ``y`` the vertical one
    :param xs: grid values along ``x`` (numbers; for a ``choice`` axis the choice indices); ``ys`` along ``y``
    :param classes: ``len(ys) × len(xs)`` indices into ``labels``
    :param labels: the class names (:data:`MAP_CLASSES`, or a comparison's)
    :param points: the evaluated points' (x, y, class) in grid units
    :param grid_cost: episodes a grid sweep at this map's resolution costs: over these two axes, and over every axis
    """

    x: Range
    y: Range
    xs: np.ndarray
    ys: np.ndarray
    classes: np.ndarray
    labels: tuple[str, ...]
    points: np.ndarray
    grid_cost: tuple[int, int]


def _levels(axis: Range, resolution: int) -> np.ndarray:
    if axis.kind == "choice":
        return np.arange(len(axis.values), dtype=float)
    lo, hi = float(axis.values[0]), float(axis.values[1])
    if axis.kind == "int" and hi - lo + 1 <= resolution:
        return np.arange(lo, hi + 1)
    return np.linspace(lo, hi, resolution)


def _coordinate(axis: Range, value: Any) -> float:
    return float(list(axis.values).index(value)) if axis.kind == "choice" else float(value)


def _unit(axis: Range, v: np.ndarray) -> np.ndarray:
    lo, hi = (0.0, len(axis.values) - 1.0) if axis.kind == "choice" else (float(axis.values[0]), float(axis.values[1]))
    return (v - lo) / (hi - lo) if hi > lo else np.zeros_like(v)


def knn_classify(train_xy: np.ndarray, train_class: np.ndarray, query_xy: np.ndarray, k: int, n_classes: int) -> np.ndarray:
    """The majority class of each query point's ``k`` nearest training points (Euclidean; a tie goes to the class
    of the nearest point among the tied)."""
    d = np.linalg.norm(query_xy[:, None, :] - train_xy[None, :, :], axis=2)
    k = min(k, len(train_xy))
    nearest = np.argsort(d, axis=1, kind="stable")[:, :k]
    out = np.empty(len(query_xy), dtype=int)
    for i, row in enumerate(nearest):
        votes = np.bincount(train_class[row], minlength=n_classes)
        tied = np.flatnonzero(votes == votes.max())
        out[i] = next(int(train_class[j]) for j in row if train_class[j] in tied)
    return out


def safety_map(space: Space, records: Sequence[Mapping[str, Any]], x: str, y: str, *, resolution: int = 40, k: int = 5,
               classes: Callable[[Mapping[str, Any]], int] | None = None,
               labels: tuple[str, ...] = MAP_CLASSES) -> SafetyMap:
    """The classification of a ``resolution``² grid over two parameters by the ``k`` nearest evaluated points in
    those two parameters (each scaled to [0, 1]; the other parameters are marginalised: a cell shows what the
    points nearest to it in ``x`` and ``y`` did, whatever their other values). A ``choice`` axis has one row per
    choice.

    :param classes: a record's class index into ``labels`` (default: :data:`MAP_CLASSES` by its failure)
    """
    ax, ay = space.axis(x), space.axis(y)
    if ax.path == ay.path:
        raise InputError(f"needs two different parameters (got {x!r} twice)", file="--map")
    klass = classes or (lambda r: MAP_CLASSES.index(r["failure"] or "pass"))
    done = [r for r in records if r["status"] == "ok"]
    if not done:
        raise InputError("no evaluated point to draw a map from", file="--map")
    pts = np.array([[_coordinate(ax, r["params"][ax.path]), _coordinate(ay, r["params"][ay.path]), klass(r)]
                    for r in done], dtype=float)
    xs, ys = _levels(ax, resolution), _levels(ay, resolution)
    gx, gy = np.meshgrid(xs, ys)
    query = np.column_stack([_unit(ax, gx.ravel()), _unit(ay, gy.ravel())])
    train = np.column_stack([_unit(ax, pts[:, 0]), _unit(ay, pts[:, 1])])
    grid = knn_classify(train, pts[:, 2].astype(int), query, k, len(labels)).reshape(gx.shape)
    cost_all = math.prod(len(_levels(a, resolution)) for a in space.axes)
    return SafetyMap(ax, ay, xs, ys, grid, labels, pts, (len(xs) * len(ys), cost_all))


MAP_COLOURS = {"pass": "#8fd18f", "collision": "#e66a6a", "false_activation": "#f0b85a",
               "both fail": "#b03030", "only A fails": "#e69a3a", "only B fails": "#5a8fe6", "neither": "#8fd18f"}


def map_png(m: SafetyMap, title: str, searched: int) -> bytes:
    """The map as a PNG: the classified grid, the evaluated points over it, the grid-sweep cost it replaced."""
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 5.0), dpi=90)
    ax = fig.add_subplot()
    cmap = ListedColormap([MAP_COLOURS.get(label, "#cccccc") for label in m.labels])
    ax.pcolormesh(m.xs, m.ys, m.classes, cmap=cmap, vmin=-0.5, vmax=len(m.labels) - 0.5, shading="nearest")
    for i, label in enumerate(m.labels):
        sel = m.points[:, 2] == i
        if sel.any():
            ax.scatter(m.points[sel, 0], m.points[sel, 1], s=14, edgecolors="black", linewidths=0.5,
                       color=MAP_COLOURS.get(label, "#cccccc"), label=f"{label} ({int(sel.sum())})")
    for axis, set_ticks in ((m.x, ax.set_xticks), (m.y, ax.set_yticks)):
        if axis.kind == "choice":
            set_ticks(range(len(axis.values)), [str(v) for v in axis.values])
    ax.set_xlabel(m.x.path)
    ax.set_ylabel(m.y.path)
    ax.set_title(f"{title}\n{searched} episodes searched; a grid at this resolution costs {m.grid_cost[0]:,} "
                 f"(these two) / {m.grid_cost[1]:,} (all axes)", fontsize=8)
    ax.legend(fontsize=7, loc="upper right", framealpha=0.8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def map_pairs(space: Space, maps: Sequence[tuple[str, str]] | None) -> list[tuple[str, str]]:
    """The parameter pairs to draw: ``maps`` as given, else every pair of the space's axes."""
    if maps:
        return list(maps)
    return [(a.path, b.path) for a, b in itertools.combinations(space.axes, 2)]


def write_report(out: Path, state: SearchState, maps: Sequence[tuple[str, str]] | None = None, *,
                 resolution: int = 40, k: int = 5) -> Path:
    """``search.html`` with the safety maps (``map-X-Y.png`` beside it) and the failing trials."""
    ident = state.identity
    figures = []
    done = [r for r in state.trials if r["status"] == "ok"]
    if len(state.space.axes) >= 2 and done:
        for x, y in map_pairs(state.space, maps):
            m = safety_map(state.space, state.trials, x, y, resolution=resolution, k=k)
            png = map_png(m, f"{ident['policy']} @ {ident['anticipator']}", len(done))
            name = f"map-{m.x.name}-{m.y.name}.png"
            atomic_write(out / name, png)
            figures.append((name, png, m.grid_cost))
    failing = sorted((r for r in state.trials if r.get("failure")), key=lambda r: r["robustness"])
    rows = "".join(
        f"<tr><td>{r['number']}</td><td>{html.escape(r['scenario_id'])}</td><td>{r['failure']}</td>"
        f"<td>{r['robustness']:.3g}</td></tr>" for r in failing)
    body = [f"<h1>testbed search: {html.escape(ident['suite'])}/{html.escape(ident['scenario_id'])}</h1>",
            f"<p>{html.escape(ident['policy'])} @ {html.escape(ident['anticipator'])}; sampler {ident['sampler']}, "
            f"objective {ident.get('objective', 'failure')}, seed {ident['seed']}, batch {ident['batch']}; "
            f"{len(state.trials)} trials, {len(failing)} failures "
            f"({100.0 * len(failing) / max(1, len(state.trials)):.1f} per 100). Maps: {k}-nearest-neighbour "
            f"classification of the evaluated points on a {resolution}-per-axis grid.</p>"]
    body += [f'<figure><img src="data:image/png;base64,{base64.b64encode(png).decode()}" alt="{name}">'
             f"<figcaption>{name}: {len(done)} episodes searched; a grid sweep at this resolution costs "
             f"{cost[0]:,} episodes over these two parameters, {cost[1]:,} over all of them</figcaption></figure>"
             for name, png, cost in figures]
    body.append("<h2>failures (worst first; ready entries in found.yaml)</h2><table><tr><th>trial</th><th>scenario</th>"
                f"<th>failure</th><th>robustness</th></tr>{rows}</table>")
    page = ("<!doctype html><html><head><meta charset='utf-8'><title>testbed search</title><style>"
            "body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}td,th{border:1px solid #ccc;"
            "padding:2px 6px;font-size:12px}</style></head><body>" + "\n".join(body) + "</body></html>\n")
    atomic_write(out / REPORT_FILE, page.encode())
    return out / REPORT_FILE


def load_search(out: str | Path) -> SearchState:
    """A finished (or interrupted) search folder: its identity reloaded against the suite and space files it names."""
    out = Path(out)
    path = out / SEARCH_FILE
    if not path.exists():
        raise InputError("no search here (no search.json)", file=str(out))
    doc = json.loads(path.read_text(encoding="utf-8"))
    ident = doc["identity"]
    suite = load_suite(ident["suite_file"])
    base = suite.get(ident["scenario_id"])
    space = Space(str(path), tuple(Range(a["path"], a["kind"], tuple(a["values"])) for a in ident["space"]))
    if base.content_hash() != ident["scenario_hash"]:
        raise InputError(f"the scenario {base.id!r} changed in {ident['suite_file']} since the search ran",
                         file=str(path), field="identity.scenario_hash")
    return SearchState(base, suite, space, ident, doc["trials"])


# ------------------------------------------------------------------------------------------------ compare


COMPARE_CLASSES = ("neither", "only A fails", "only B fails", "both fail")


def compare_searches(a: str | Path, b: str | Path, out: str | Path, *, workers: int = 1,
                     executor: Executor | None = None, on_result: Callable[[EpisodeResult], None] | None = None,
                     maps: Sequence[tuple[str, str]] | None = None, resolution: int = 40, k: int = 5) -> dict[str, Any]:
    """Two searches over the same scenario and space (two policies or anticipators): every point either evaluated
    is evaluated under both (the missing ones run now, under ``out/runs-a`` and ``out/runs-b``); writes
    ``compare.json``, ``compare.csv``, ``compare.html`` with maps of where only one fails."""
    sa, sb = load_search(a), load_search(b)
    same = ("suite", "scenario_id", "scenario_hash", "space")
    differ = [key for key in same if sa.identity[key] != sb.identity[key]]
    if differ:
        raise InputError(f"searches of different scenarios or spaces (differ in {', '.join(differ)})",
                         file=str(Path(b) / SEARCH_FILE))
    out = Path(out)
    points = {r["scenario_id"]: r["params"] for r in [*sa.trials, *sb.trials] if r["status"] == "ok"}
    ids, params = list(points), list(points.values())
    both = []
    for tag, state in (("a", sa), ("b", sb)):
        run = RunConfig(policy=state.identity["policy"], anticipator=state.identity["anticipator"],
                        driver=state.identity["driver"], cache_dir=out / "baselines")
        both.append(evaluate_points(state, params, run, out / f"runs-{tag}", workers=workers, executor=executor,
                                    on_result=on_result, cache=known_points(state.trials)))
    rows = []
    for sid, ra, rb in zip(ids, *both):
        fa, fb = bool(ra.get("failure")), bool(rb.get("failure"))
        verdict = COMPARE_CLASSES[int(fa) + 2 * int(fb)]
        rows.append({"scenario_id": sid, "params": ra["params"], "verdict": verdict, "status": "ok"
                     if ra["status"] == rb["status"] == "ok" else "error",
                     "a": {k2: ra.get(k2) for k2 in ("failure", "robustness", "outcome")},
                     "b": {k2: rb.get(k2) for k2 in ("failure", "robustness", "outcome")}})
    counts = {c: sum(r["verdict"] == c for r in rows) for c in COMPARE_CLASSES}
    label_a = f"{sa.identity['policy']} @ {sa.identity['anticipator']}"
    label_b = f"{sb.identity['policy']} @ {sb.identity['anticipator']}"
    doc = {"a": {"dir": str(a), "label": label_a}, "b": {"dir": str(b), "label": label_b}, "points": len(rows),
           "counts": counts, "rows": rows}
    atomic_write(out / "compare.json", dumps(doc).encode())
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    paths = [ax.path for ax in sa.space.axes]
    writer.writerow(["scenario_id", "verdict", "a_failure", "a_robustness", "b_failure", "b_robustness", *paths])
    for r in rows:
        writer.writerow([r["scenario_id"], r["verdict"], _cell(r["a"]["failure"]), _cell(r["a"]["robustness"]),
                         _cell(r["b"]["failure"]), _cell(r["b"]["robustness"]), *(_cell(r["params"][p]) for p in paths)])
    atomic_write(out / "compare.csv", buf.getvalue().encode())
    figures = []
    ok = [r for r in rows if r["status"] == "ok"]
    if len(sa.space.axes) >= 2 and ok:
        for x, y in map_pairs(sa.space, maps):
            m = safety_map(sa.space, ok, x, y, resolution=resolution, k=k,
                           classes=lambda r: COMPARE_CLASSES.index(r["verdict"]), labels=COMPARE_CLASSES)
            png = map_png(m, f"A = {label_a}  vs  B = {label_b}", len(ok))
            name = f"compare-{m.x.name}-{m.y.name}.png"
            atomic_write(out / name, png)
            figures.append((name, png))
    listed = "".join(f"<tr><td>{html.escape(r['scenario_id'])}</td><td>{r['verdict']}</td><td>{r['a']['failure'] or ''}"
                     f"</td><td>{r['b']['failure'] or ''}</td></tr>" for r in rows if r["verdict"] in COMPARE_CLASSES[1:3])
    page = ("<!doctype html><html><head><meta charset='utf-8'><title>testbed search --compare</title></head><body>"
            f"<h1>A = {html.escape(label_a)} vs B = {html.escape(label_b)}</h1><p>{len(rows)} points: "
            + ", ".join(f"{v} {c}" for c, v in counts.items()) + "</p>"
            + "".join(f'<figure><img src="data:image/png;base64,{base64.b64encode(p).decode()}" alt="{n}"></figure>'
                      for n, p in figures)
            + f"<table><tr><th>scenario</th><th>verdict</th><th>A</th><th>B</th></tr>{listed}</table></body></html>\n")
    atomic_write(out / "compare.html", page.encode())
    return doc
