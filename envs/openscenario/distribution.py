"""``ParameterValueDistribution`` files: a scenario file and the parameter sets to run it with.

Only ``Deterministic`` distributions expand (a ``Stochastic`` one would draw values no other tool reproduces):
every ``DeterministicSingleParameterDistribution`` (``DistributionSet`` of elements or ``DistributionRange``
with ``stepWidth``) and every ``DeterministicMultiParameterDistribution`` (``ValueSetDistribution`` of
``ParameterValueSet`` s) is one factor, and the parameter sets are their full grid, in file order. The
``ScenarioFile`` is resolved relative to the distribution file's folder.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path

from envs.errors import InputError
from envs.openscenario.xmlsafe import Node

MAX_SETS = 10_000
"""Most parameter sets one distribution may expand into (the suite loader's per-entry limit)."""


@dataclass(frozen=True)
class Distribution:
    """An expanded distribution: the scenario file and one ``{parameter: value text}`` per parameter set."""

    scenario_file: Path
    sets: tuple[dict[str, str], ...]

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
    if stochastic is not None:
        raise no(stochastic, f"{p}/Stochastic",
                 "stochastic distributions are not supported (their draws are not reproducible); use Deterministic")
    det = node.child("Deterministic")
    if det is None:
        raise no(node, p, "needs a Deterministic distribution")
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
        rng = dr.child("Range")
        if rng is None:
            raise no(dr, f"{where}/DistributionRange", "needs stepWidth and a Range with lowerLimit, upperLimit")
        try:
            step = float(dr.attrs.get("stepWidth", "nan"))
            lo, hi = float(rng.attrs.get("lowerLimit", "nan")), float(rng.attrs.get("upperLimit", "nan"))
        except ValueError:
            raise no(dr, f"{where}/DistributionRange",
                     "needs stepWidth and a Range with lowerLimit, upperLimit") from None
        if not (math.isfinite(step) and math.isfinite(lo) and math.isfinite(hi)) or step <= 0 or lo > hi:
            raise no(dr, f"{where}/DistributionRange", f"needs stepWidth > 0 and lowerLimit <= upperLimit "
                                                       f"(got {step:g}, {lo:g}..{hi:g})")
        n = int(math.floor((hi - lo) / step + 1e-9)) + 1
        if n > MAX_SETS:
            raise no(dr, f"{where}/DistributionRange", f"holds {n:,} values; at most {MAX_SETS:,}")
        return [_text(round(lo + k * step, 9)) for k in range(n)]
    raise no(d, where, "needs a DistributionSet or a DistributionRange (UserDefinedDistribution is not supported)")


def _text(x: float) -> str:
    """A range value as text: ``10`` rather than ``10.0``."""
    return str(int(x)) if float(x).is_integer() else repr(x)
