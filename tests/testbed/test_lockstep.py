"""Lockstep batching (``--batch-episodes B``): several episodes advanced together, their frames encoded as one batch,
give what one episode at a time gives — the same steps, probabilities within 1e-6, the same warnings and outcomes,
the same files — with either executor and whatever B."""

from __future__ import annotations

import csv
import gzip
import io
import json

import numpy as np
import pytest
from shard_support import comparable, write_scale_suite

from envs.loop import LockstepEpisode, episode_steps, lockstep_steps
from envs.suite import load_suites
from model.registry import make_anticipator
from policies import make_policy
from testbed.cli import main
from testbed.runner import RunConfig, batch_jobs, plan_episodes, produce_episode, produce_episodes, run_suites

PIXEL = "model:model/checkpoints/default/model.safetensors"


def _scale_jobs(tmp_path):
    suites = load_suites([str(write_scale_suite(tmp_path))])
    return suites, plan_episodes(suites)


def _steps(steps) -> list[tuple]:
    return [(s.truth.step, s.truth.time_s, s.probability, s.fresh, s.warning, s.brake_demand_ms2, s.done,
             s.truth.ego.x_m, s.truth.ego.speed_ms) for s in steps]


def test_lockstep_steps_interleave_exactly_what_each_episode_gives(tmp_path):
    """Episodes of different lengths, one decimated (a 10 Hz anticipator on a 20 Hz scenario) and one without an
    anticipator: every episode's steps, in order, equal its own loop's."""
    _, jobs = _scale_jobs(tmp_path)
    picks = [jobs[0], jobs[2], jobs[3]]  # 3 s crash, 2 s look-alike, 4 s FCW
    fps = [None, 10, None]

    def parts(i):
        anticipator = make_anticipator("ttc-oracle" if fps[i] is None else f"ttc-oracle:fps={fps[i]}")
        policy = make_policy("warning-aeb")
        return dict(brake=policy.brake_config(), anticipator=anticipator if i != 2 else None, policy=policy)

    alone = [_steps(episode_steps(j.scenario, j.seed, **parts(i))) for i, j in enumerate(picks)]
    episodes = [LockstepEpisode(j.scenario, j.seed, **parts(i)) for i, j in enumerate(picks)]
    together: list[list[tuple]] = [[] for _ in picks]
    order = []
    for i, step in lockstep_steps(episodes):
        together[i].append(_steps([step])[0])
        order.append(i)
    assert together == alone
    assert order != sorted(order)  # interleaved, not one after another
    assert len({len(s) for s in alone}) == 3  # the lengths differ: episodes drop out as they end


def test_batch_jobs_groups_in_order():
    assert batch_jobs(list("abcde"), 2) == [("a", "b"), ("c", "d"), ("e",)]
    assert batch_jobs(list("ab"), 5) == [("a", "b")]
    with pytest.raises(Exception, match="--batch-episodes: must be >= 1"):
        batch_jobs(list("ab"), 0)


def _probabilities(output) -> np.ndarray:
    """The intervention run's P(accident) per step, from the episode's step log."""
    [name] = [k for k in output.files if k.endswith(".csv.gz")]
    rows = csv.DictReader(io.StringIO(gzip.decompress(output.files[name]).decode()))
    return np.array([float(r["probability"]) for r in rows if r["run"] == "intervention"])


@pytest.mark.slow
def test_pixel_model_batched_frames_equal_one_at_a_time(tmp_path):
    """The shipped pixel model (detector crops through the state estimator) on five episodes in one lockstep batch:
    P within 1e-6 of B = 1 at every step, and the same warnings, outcomes and scores."""
    _, jobs = _scale_jobs(tmp_path)
    config = RunConfig(policy="warning-aeb", anticipator=PIXEL)
    batch = jobs[:5]
    alone = [produce_episode(job, config) for job in batch]
    together = produce_episodes(batch, config)
    assert [o.result["status"] for o in together] == ["ok"] * 5
    for a, b in zip(alone, together):
        pa, pb = _probabilities(a), _probabilities(b)
        assert pa.shape == pb.shape and np.nanmax(np.abs(pa - pb)) <= 1e-6
        keep = ("outcome", "passed", "warning", "intervention", "baseline", "failures")
        assert {k: a.result.get(k) for k in keep} == {k: b.result.get(k) for k in keep}


@pytest.mark.slow
def test_batched_run_equals_unbatched_on_the_process_pool(tmp_path):
    """``run_suites`` with 2 local workers and batches of 4 (a short last batch) writes what 1 worker, B = 1 does;
    an episode that cannot start (its driver model is missing) is an error entry and its batch-mates still run."""
    suites, _ = _scale_jobs(tmp_path)
    config = RunConfig(policy="ttc-aeb")
    one = run_suites(suites, config, tmp_path / "one")
    batched = run_suites(suites, config, tmp_path / "batched", workers=2, batch_episodes=4)
    assert comparable(batched) == comparable(one)
    for path in (tmp_path / "one" / "episodes").iterdir():
        assert (tmp_path / "batched" / "episodes" / path.name).read_bytes() == path.read_bytes()

    _, jobs = _scale_jobs(tmp_path)
    broken = RunConfig(policy="ttc-aeb", driver=f"sb3:{tmp_path / 'missing.zip'}")
    outputs = produce_episodes(jobs[:2], broken) + produce_episodes(jobs[:2], config)
    assert [o.result["status"] for o in outputs] == ["error", "error", "ok", "ok"]
    assert "missing.zip" in outputs[0].result["error"]


def test_cli_batch_episodes_is_checked_before_anything_runs(tmp_path, capsys):
    suite = write_scale_suite(tmp_path)
    rc = main(["run", str(suite), "--out", str(tmp_path / "o"), "--batch-episodes", "0", "--no-report"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and err[-1] == "error: --batch-episodes: must be >= 1 (got 0)" and not (tmp_path / "o").exists()


@pytest.mark.slow
def test_cli_batch_episodes_writes_what_one_at_a_time_does(tmp_path):
    suite = write_scale_suite(tmp_path)
    common = ["--policy", "ttc-aeb", "--no-cache", "--no-report"]
    assert main(["run", str(suite), "--out", str(tmp_path / "a"), *common]) in (0, 1)
    assert main(["run", str(suite), "--out", str(tmp_path / "b"), *common, "-B", "3"]) in (0, 1)
    docs = [json.loads((tmp_path / o / "results.json").read_text()) for o in ("a", "b")]
    assert comparable(docs[0]) == comparable(docs[1])


def test_a_batch_that_raises_runs_its_episodes_one_by_one(tmp_path, monkeypatch):
    """Should the lockstep run itself raise, the batch's episodes run again one at a time: the outputs are what
    B = 1 gives, not a batch of errors."""
    import testbed.runner as runner

    _, jobs = _scale_jobs(tmp_path)
    config = RunConfig(policy="ttc-aeb")
    alone = [produce_episode(job, config).result for job in jobs[:2]]

    def broken(*args, **kwargs):
        raise RuntimeError("lockstep failed")

    monkeypatch.setattr(runner, "simulate_lockstep", broken)
    assert [o.result for o in produce_episodes(jobs[:2], config)] == alone
