"""CI shards: ``testbed run --shard I/N`` runs a deterministic 1/N of a plan's episodes, balanced by cost.

The split is computed from the plan alone, so every CI job of a matrix computes the same one without talking to
the others: each episode's expected cost is its decision steps (``duration_s × fps``, an upper bound: an episode
may end early) times what one step costs — the baseline's simulated step, the intervention's, and the
anticipator's per-frame cost (:data:`FRAME_COST`, in simulated steps, from ``bench/scale.py``). Episodes are dealt
longest first (ties in plan order) to the shard with the least cost so far (ties to the lowest index): the
classic LPT schedule, within 4/3 of the best possible makespan.

A sharded run's ``results.json`` has a ``shard`` section (:func:`shard_section`) naming its index, the shard
count, the plan's size and digest, the plan positions of its episodes and the NHTSA FCW expectations of the whole
plan, which ``testbed merge`` (:mod:`testbed.merge`) needs to put the shards back together.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from envs.errors import InputError
from envs.specs import parse_spec

FRAME_COST: dict[str, float] = {"ttc-oracle": 0.0, "noisy-oracle": 0.0, "objects": 3.6, "model": 8.2}
"""Anticipator cost per decision step beyond the simulation, in simulated decision steps (measured per
anticipator by ``bench/scale.py``; see ``docs/scaling.md``). Oracles read the ground truth: nothing; the objects
reference runs the detector, the sensor model and a small network; ``model:`` renders the dashcam and runs the
image network. Unknown names cost as ``model``."""
STEPS_PER_EPISODE_RUN = 2.0
"""Simulated runs per episode: the baseline replay and the intervention run."""


@dataclass(frozen=True)
class Shard:
    """One shard of a plan: ``index`` of ``count``, 1-based (``--shard 2/4``).

    :param index: 1 .. count
    :param count: shards the plan is split into
    """

    index: int
    count: int

    @classmethod
    def parse(cls, text: str, source: str = "--shard") -> Shard:
        """``I/N`` as a :class:`Shard`; anything else (or I outside 1..N) is an :class:`InputError`."""
        match = re.fullmatch(r"\s*(\d+)\s*/\s*(\d+)\s*", text or "")
        if not match:
            raise InputError(f"expected I/N, e.g. 2/4 (got {text!r})", file=source)
        index, count = int(match[1]), int(match[2])
        if count < 1 or not 1 <= index <= count:
            raise InputError(f"expected 1 <= I <= N (got {index}/{count})", file=source)
        return cls(index, count)

    def __str__(self) -> str:
        return f"{self.index}/{self.count}"


def frame_cost(anticipator: str) -> float:
    """The anticipator's cost per decision step in simulated steps (:data:`FRAME_COST`, by its spec's name)."""
    try:
        name = parse_spec(anticipator, "--anticipator")[0]
    except InputError:
        name = anticipator
    return FRAME_COST.get(name, FRAME_COST["model"])


def episode_cost(job: Any, per_frame: float) -> float:
    """Expected cost of one planned episode (an :class:`testbed.runner.EpisodeJob`) in simulated decision steps:
    ``steps × (baseline + intervention + per_frame)``, ``steps = round(duration_s × fps)``."""
    scenario = job.scenario
    steps = max(1, round(scenario.duration_s * scenario.fps))
    return steps * (STEPS_PER_EPISODE_RUN + per_frame)


def assign(costs: Sequence[float], count: int) -> list[int]:
    """Shard (0-based) of each item: longest first, ties by position, to the least-loaded shard (ties: lowest)."""
    loads = [0.0] * count
    owner = [0] * len(costs)
    for position in sorted(range(len(costs)), key=lambda i: (-costs[i], i)):
        target = min(range(count), key=lambda s: (loads[s], s))
        owner[position] = target
        loads[target] += costs[position]
    return owner


def shard_positions(jobs: Sequence[Any], anticipator: str, shard: Shard) -> list[int]:
    """Plan positions (ascending) of the episodes of ``shard``."""
    per_frame = frame_cost(anticipator)
    owner = assign([episode_cost(job, per_frame) for job in jobs], shard.count)
    return [i for i, s in enumerate(owner) if s == shard.index - 1]


def plan_digest(episode_ids: Sequence[str]) -> str:
    """sha256 of a plan's episode ids in order (every shard of one plan holds the same)."""
    return hashlib.sha256("\n".join(episode_ids).encode()).hexdigest()


def shard_section(jobs: Sequence[Any], anticipator: str, shard: Shard, fcw_expects: list[list[Any]]) -> dict:
    """The ``shard`` section of a sharded run's ``results.json``.

    :param jobs: the whole plan's episodes, in plan order
    :param fcw_expects: ``[suite, scenario_id, nhtsa_fcw]`` of each planned scenario that declares NHTSA FCW
    """
    positions = shard_positions(jobs, anticipator, shard)
    per_frame = frame_cost(anticipator)
    costs = [episode_cost(job, per_frame) for job in jobs]
    return {"index": shard.index, "count": shard.count, "planned": len(jobs),
            "plan_sha256": plan_digest([job.episode_id for job in jobs]),
            "cost": sum(costs[i] for i in positions), "plan_cost": sum(costs),
            "positions": positions, "nhtsa_fcw_expects": fcw_expects}
