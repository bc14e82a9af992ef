"""``ParameterValueDistribution`` files: a scenario file and the parameter sets to run it with.

* ``Deterministic``: every ``DeterministicSingleParameterDistribution`` (``DistributionSet`` of elements or
  ``DistributionRange`` with ``stepWidth``) and every ``DeterministicMultiParameterDistribution``
  (``ValueSetDistribution`` of ``ParameterValueSet`` s) is one factor, and the parameter sets are their full grid,
  in file order.
* ``Stochastic`` (``numberOfTestRuns``, ``randomSeed``): one parameter set per test run; each run draws every
  ``StochasticDistribution`` in file order from one generator, numpy's PCG64 seeded with ``randomSeed`` (0 when
  the file gives none; a distribution with a ``randomSeed`` of its own draws from a generator of its own). So the
  same file gives the same scenarios, byte for byte, on every machine; another tool's draws differ (the standard
  fixes no generator). :func:`draw` documents each kind; a ``Range`` truncates by redrawing. Drawn numbers are
  rounded to :data:`DRAW_DECIMALS` decimals, the text the scenario and its id carry.

The ``ScenarioFile`` is resolved relative to the distribution file's folder.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from envs.errors import InputError
from envs.openscenario.xmlsafe import Node

MAX_SETS = 10_000
"""Most parameter sets one distribution may expand into (the suite loader's per-entry limit)."""
DRAW_DECIMALS = 6
"""Decimals a stochastic draw is rounded to (its text in the scenario and in the scenario's id)."""
MAX_REDRAWS = 10_000
"""Draws tried per value before a ``Range`` that the distribution almost never reaches is an error."""


@dataclass(frozen=True)
class Distribution:
    """An expanded distribution: the scenario file and one ``{parameter: value text}`` per parameter set."""

    scenario_file: Path
    sets: tuple[dict[str, str], ...]
    stochastic: bool = False

    @property
    def varying(self) -> list[str]:
        """The parameters that take more than one value, in file order (they name the scenario ids)."""
        names: list[str] = []
        for s in self.sets:
            for name in s:
                if name not in names and len({t.get(name) for t in self.sets}) > 1:
                    names.append(name)
        return names


def read_distribution(node: Node, base: Path) -> Distribution:  # noqa: C901 - one branch per distribution element
    """Expand a ``ParameterValueDistribution`` element (``base``: the folder of its file)."""
    p = "OpenSCENARIO/ParameterValueDistribution"

    def no(n: Node, where: str, reason: str) -> InputError:
        return InputError(reason, file=n.file or None, field=f"{where} (line {n.line})")

    sf = node.child("ScenarioFile")
    if sf is None or not sf.attrs.get("filepath"):
        raise no(node, f"{p}/ScenarioFile", "a distribution needs ScenarioFile filepath=...")
    if sf.attrs["filepath"].startswith("$"):
        raise no(sf, f"{p}/ScenarioFile", "the scenario file of a distribution cannot be a parameter")
    scenario = Path(sf.attrs["filepath"])
    scenario = scenario if scenario.is_absolute() else base / scenario
    stochastic = node.child("Stochastic")
    det = node.child("Deterministic")
    if stochastic is not None and det is not None:
        raise no(stochastic, f"{p}/Stochastic", "a distribution is Deterministic or Stochastic, not both")
    if stochastic is not None:
        return Distribution(scenario, _stochastic_sets(stochastic, f"{p}/Stochastic", no), stochastic=True)
    if det is None:
        raise no(node, p, "needs a Deterministic or a Stochastic distribution")
    factors: list[list[dict[str, str]]] = []
    for d in det.children:
        dp = f"{p}/Deterministic/{d.tag}"
        if d.tag == "DeterministicSingleParameterDistribution":
            name = d.attrs.get("parameterName", "")
            if not name:
                raise no(d, dp, "needs parameterName")
            factors.append([{name: v} for v in _single(d, f"{dp}[{name}]", no)])
        elif d.tag == "DeterministicMultiParameterDistribution":
            vsd = d.child("ValueSetDistribution")
            if vsd is None:
                raise no(d, dp, "needs a ValueSetDistribution")
            sets = []
            for k, pvs in enumerate(vsd.all("ParameterValueSet")):
                sets.append({a.attrs.get("parameterRef", ""): a.attrs.get("value", "")
                             for a in pvs.all("ParameterAssignment")})
                if "" in sets[-1]:
                    raise no(pvs, f"{dp}/ValueSetDistribution/ParameterValueSet[{k}]",
                             "a ParameterAssignment needs parameterRef")
            if not sets:
                raise no(vsd, f"{dp}/ValueSetDistribution", "needs at least one ParameterValueSet")
            factors.append(sets)
        else:
            raise no(d, dp, f"unknown deterministic distribution {d.tag!r}")
    if not factors:
        raise no(det, f"{p}/Deterministic", "holds no parameter distribution")
    count = math.prod(len(f) for f in factors)
    if count > MAX_SETS:
        raise no(det, f"{p}/Deterministic", f"expands into {count:,} parameter sets; at most {MAX_SETS:,}")
    sets = []
    for combo in itertools.product(*factors):
        merged: dict[str, str] = {}
        for part in combo:
            for name, value in part.items():
                if name in merged:
                    raise no(det, f"{p}/Deterministic", f"parameter {name!r} is distributed twice")
                merged[name] = value
        sets.append(merged)
    return Distribution(scenario, tuple(sets))


def _single(d: Node, where: str, no) -> list[str]:
    """The values of one single-parameter distribution, as text."""
    ds, dr = d.child("DistributionSet"), d.child("DistributionRange")
    if ds is not None:
        values = [e.attrs.get("value", "") for e in ds.all("Element")]
        if not values:
            raise no(ds, f"{where}/DistributionSet", "needs at least one Element")
        return values
    if dr is not None:
        rp = f"{where}/DistributionRange"
        step = _number(dr, "stepWidth", rp, no, required=True)
        if step <= 0:
            raise no(dr, rp, f"stepWidth must be > 0 (got {step:g})")
        lo, hi = _range(dr, rp, no, required=True)  # type: ignore[misc]  # required
        n = int(math.floor((hi - lo) / step + 1e-9)) + 1
        if n > MAX_SETS:
            raise no(dr, rp, f"holds {n:,} values; at most {MAX_SETS:,}")
        return [_text(round(lo + k * step, 9)) for k in range(n)]
    raise no(d, where, "needs a DistributionSet or a DistributionRange (UserDefinedDistribution is not supported)")


def _stochastic_sets(node: Node, where: str, no) -> tuple[dict[str, str], ...]:
    """The parameter sets of a ``Stochastic`` element: one per test run, drawn as the module docstring says."""
    runs = _number(node, "numberOfTestRuns", where, no, required=True)
    if not float(runs).is_integer() or not 1 <= runs <= MAX_SETS:
        raise no(node, where, f"numberOfTestRuns must be a whole number from 1 to {MAX_SETS:,} (got {runs:g})")
    shared = np.random.default_rng(_seed(node, where, no))
    draws: list[tuple[str, Node, np.random.Generator]] = []
    for k, sd in enumerate(node.all("StochasticDistribution")):
        name = sd.attrs.get("parameterName", "")
        sp = f"{where}/StochasticDistribution[{k}]"
        if not name:
            raise no(sd, sp, "needs parameterName")
        if any(name == other for other, _, _ in draws):
            raise no(sd, sp, f"parameter {name!r} is distributed twice")
        if len(sd.children) != 1:
            raise no(sd, sp, "needs exactly one distribution element")
        own = "randomSeed" in sd.attrs
        draws.append((name, sd, np.random.default_rng(_seed(sd, sp, no)) if own else shared))
    if not draws:
        raise no(node, where, "holds no StochasticDistribution")
    return tuple({name: draw(sd.children[0], rng, f"{where}/StochasticDistribution[{name}]", no)
                  for name, sd, rng in draws} for _ in range(int(runs)))


def draw(d: Node, rng: np.random.Generator, where: str, no) -> str:
    """One value of the stochastic distribution element ``d``, as text.

    * ``NormalDistribution``: ``rng.normal(expectedValue, sqrt(variance))``;
    * ``LogNormalDistribution``: ``expectedValue`` and ``variance`` are the distribution's own mean m and
      variance v, so the underlying normal has σ² = ln(1 + v/m²) and μ = ln m − σ²/2 (``rng.lognormal(μ, σ)``);
    * ``UniformDistribution``: ``rng.uniform`` over its ``Range``;
    * ``PoissonDistribution``: ``rng.poisson(expectedValue)``, a whole number;
    * ``Histogram``: a bin by its weight (``rng.choice``), then uniform over the bin's ``Range``;
    * ``ProbabilityDistributionSet``: an ``Element``'s ``value`` by its weight (``rng.choice``), as written.

    An optional ``Range`` (inclusive limits) on the normal, log-normal and Poisson distributions truncates them:
    a draw outside it is drawn again (at most :data:`MAX_REDRAWS` times).
    """
    kind = f"{where}/{d.tag}"
    if d.tag == "ProbabilityDistributionSet":
        elements = d.all("Element")
        if not elements:
            raise no(d, kind, "needs at least one Element")
        weights = _weights(elements, kind, no)
        return elements[int(rng.choice(len(elements), p=weights))].attrs.get("value", "")
    if d.tag == "Histogram":
        bins = d.all("HistogramBin")
        if not bins:
            raise no(d, kind, "needs at least one HistogramBin")
        weights = _weights(bins, kind, no)
        k = int(rng.choice(len(bins), p=weights))
        lo, hi = _range(bins[k], f"{kind}/HistogramBin[{k}]", no, required=True)  # type: ignore[misc]  # required
        return _text(round(float(rng.uniform(lo, hi)), DRAW_DECIMALS))
    if d.tag == "UniformDistribution":
        lo, hi = _range(d, kind, no, required=True)  # type: ignore[misc]  # required
        return _text(round(float(rng.uniform(lo, hi)), DRAW_DECIMALS))
    if d.tag in ("NormalDistribution", "LogNormalDistribution", "PoissonDistribution"):
        mean = _number(d, "expectedValue", kind, no, required=True)
        if d.tag == "PoissonDistribution":
            if mean < 0:
                raise no(d, kind, f"expectedValue must be >= 0 (got {mean:g})")
            sample = lambda: float(rng.poisson(mean))  # noqa: E731 - one of three samplers
        else:
            var = _number(d, "variance", kind, no, required=True)
            if var < 0:
                raise no(d, kind, f"variance must be >= 0 (got {var:g})")
            if d.tag == "NormalDistribution":
                sample = lambda: float(rng.normal(mean, math.sqrt(var)))  # noqa: E731
            else:
                if mean <= 0:
                    raise no(d, kind, f"expectedValue of a log-normal distribution must be > 0 (got {mean:g})")
                s2 = math.log1p(var / (mean * mean))
                mu, sigma = math.log(mean) - s2 / 2.0, math.sqrt(s2)
                sample = lambda: float(rng.lognormal(mu, sigma))  # noqa: E731
        limits = _range(d, kind, no, required=False)
        for _ in range(MAX_REDRAWS):
            x = sample()
            if limits is None or limits[0] <= x <= limits[1]:
                return _text(round(x, DRAW_DECIMALS))
        raise no(d, kind, f"no draw fell inside its Range in {MAX_REDRAWS:,} tries (a Range in the far tail)")
    if d.tag == "UserDefinedDistribution":
        raise no(d, kind, "a UserDefinedDistribution is defined by another tool and cannot be drawn here")
    raise no(d, kind, f"unknown stochastic distribution {d.tag!r}")


def _number(n: Node, attr: str, where: str, no, required: bool) -> float:
    """Attribute ``attr`` of ``n`` as a finite number (a distribution file declares no parameters to refer to)."""
    text = n.attrs.get(attr)
    if text is None:
        if required:
            raise no(n, where, f"needs {attr}")
        return math.nan
    try:
        x = float(text)
    except ValueError:
        raise no(n, where, f"{attr} must be a number (got {text!r})") from None
    if not math.isfinite(x):
        raise no(n, where, f"{attr} must be finite (got {text!r})")
    return x


def _seed(n: Node, where: str, no) -> int:
    """The ``randomSeed`` of ``n`` as a generator seed (0 when absent)."""
    if "randomSeed" not in n.attrs:
        return 0
    x = _number(n, "randomSeed", where, no, required=True)
    if not x.is_integer() or x < 0:
        raise no(n, where, f"randomSeed must be a whole number >= 0 (got {x:g})")
    return int(x)


def _range(n: Node, where: str, no, required: bool) -> tuple[float, float] | None:
    """The ``Range`` child of ``n``: ``(lowerLimit, upperLimit)``, or None when it has none and none is required."""
    r = n.child("Range")
    if r is None:
        if required:
            raise no(n, where, "needs a Range with lowerLimit and upperLimit")
        return None
    lo = _number(r, "lowerLimit", f"{where}/Range", no, required=True)
    hi = _number(r, "upperLimit", f"{where}/Range", no, required=True)
    if lo > hi:
        raise no(r, f"{where}/Range", f"lowerLimit must be <= upperLimit (got {lo:g}..{hi:g})")
    return lo, hi


def _weights(items: list[Node], where: str, no) -> np.ndarray:
    """The ``weight`` attributes of ``items``, normalised to sum 1 (each >= 0, at least one > 0)."""
    w = np.array([_number(i, "weight", where, no, required=True) for i in items])
    if (w < 0).any() or w.sum() <= 0:
        raise no(items[0], where, "weights must be >= 0 and not all 0")
    return w / w.sum()


def _text(x: float) -> str:
    """A range value as text: ``10`` rather than ``10.0``."""
    return str(int(x)) if float(x).is_integer() else repr(x)
