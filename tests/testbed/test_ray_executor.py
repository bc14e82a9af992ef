"""The Ray executor: the same episodes as the local pool, dead actors replaced, lost jobs recorded, and a one-line
error without Ray. One local Ray instance serves every test (the session fixture ``ray_session``)."""

from __future__ import annotations

import json
import sys

import pytest
from shard_support import EPISODES, comparable, dies_on_two, double, negate, raises_on_two, write_scale_suite

from envs.errors import InputError
from envs.suite import load_suites
from testbed.cli import main
from testbed.pool import make_executor, run_pool
from testbed.runner import RunConfig, run_suites


def test_ray_executor_without_ray_is_one_line_input_error(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    with pytest.raises(InputError, match=r"--executor: Ray is not installed: pip install 'anticipation-testbed\[ray\]'"):
        make_executor("ray", 2, 10)
    with pytest.raises(InputError, match="unknown executor 'dask'"):
        make_executor("dask", 2, 10)
    rc = main(["run", str(write_scale_suite(tmp_path)), "--out", str(tmp_path / "o"), "--executor", "ray",
               "--no-cache", "--no-report"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and err[-1].startswith("error: --executor: Ray is not installed") and not (tmp_path / "o").exists()


@pytest.mark.slow
def test_jobs_lost_with_their_actor_are_retried_then_recorded(ray_session):
    from testbed.ray_executor import RayExecutor

    done: list = []
    executor = RayExecutor(2, retries=1, depth=1)  # one job per actor: a death loses no bystander
    run_pool(dies_on_two, [1, 2, 3, 4, 5], 2, done.append, executor=executor, on_lost=lambda job, why: ("lost", job))
    assert sorted(done, key=str) == sorted([-1, ("lost", 2), -3, -4, -5], key=str)
    assert executor.timings["replaced"] == 2  # the first try and the one retry each killed an actor
    with pytest.raises(ValueError, match="two"):  # an exception of the job itself propagates, as locally
        run_pool(raises_on_two, [1, 2, 3], 2, lambda _: None, executor=RayExecutor(2))
    ok: list = []
    run_pool(negate, list(range(7)), 2, ok.append, executor=RayExecutor(2, depth=3))
    assert sorted(ok) == sorted(-x for x in range(7))
    with pytest.raises(InputError, match="--ray-num-gpus: an actor needs 1000 GPUs but the Ray cluster has"):
        run_pool(negate, [1], 1, ok.append, executor=RayExecutor(1, num_gpus=1000))  # would wait forever


@pytest.mark.slow
def test_an_entered_executor_keeps_its_actors_between_runs(ray_session):
    from testbed.ray_executor import RayExecutor

    done: list = []
    with RayExecutor(2) as executor:
        run_pool(negate, [1, 2, 3], 2, done.append, executor=executor)
        kept = list(executor.actors)
        pids = set(ray_session.get([a.ready.remote() for a in kept]))
        run_pool(double, [4, 5], 2, done.append, executor=executor)  # another fn: the same actors, re-bound
        assert executor.actors == kept and executor.timings["replaced"] == 0
        ray_session.kill(kept[1])  # an actor lost between runs is replaced when the next run starts
        run_pool(negate, [6, 7], 2, done.append, executor=executor)
        assert executor.actors[0] == kept[0] and executor.actors[1] != kept[1]
        assert ray_session.get(executor.actors[0].ready.remote()) in pids
    assert sorted(done) == sorted([-1, -2, -3, 8, 10, -6, -7])
    assert executor.actors == [] and ray_session.is_initialized()  # killed on exit; Ray was not its to stop
    ok: list = []
    run_pool(negate, [1, 2], 2, ok.append, executor=executor)  # not entered: its own actors, killed after
    assert sorted(ok) == [-2, -1] and executor.actors == []


@pytest.mark.slow
def test_ray_run_equals_local_and_survives_a_killed_actor(ray_session, tmp_path):
    from testbed.ray_executor import RayExecutor

    suites = load_suites([str(write_scale_suite(tmp_path))])
    config = RunConfig(policy="ttc-aeb")
    local = run_suites(suites, config, tmp_path / "local", workers=1)  # in-process: same bytes, no start-up

    executor = RayExecutor(2)
    killed: list[str] = []

    def kill_one(result: dict) -> None:
        if not killed:  # after the first result: one actor dies with the episodes it holds
            killed.append(result["episode_id"])
            ray_session.kill(executor.actors[0])

    ray = run_suites(suites, config, tmp_path / "ray", executor=executor, on_result=kill_one)
    assert killed and executor.timings["replaced"] == 1
    assert [e["status"] for e in ray["episodes"]] == ["ok"] * EPISODES
    assert comparable(ray) == comparable(local)
    lines = (tmp_path / "ray" / "episodes.jsonl").read_text().splitlines()
    assert sorted(json.loads(line)["episode_id"] for line in lines) == sorted(e["episode_id"] for e in local["episodes"])
    for path in (tmp_path / "local" / "episodes").iterdir():  # step logs written by the driver, byte-identical
        assert (tmp_path / "ray" / "episodes" / path.name).read_bytes() == path.read_bytes()


@pytest.mark.slow
def test_testbed_run_executor_ray_writes_what_local_does(ray_session, tmp_path):
    suite = write_scale_suite(tmp_path)
    common = ["--policy", "ttc-aeb", "--no-cache", "--no-report"]
    assert main(["run", str(suite), "--out", str(tmp_path / "l"), *common, "--workers", "1"]) in (0, 1)
    assert main(["run", str(suite), "--out", str(tmp_path / "r"), "--executor", "ray", "--ray-num-cpus", "1",
                 *common, "--workers", "2", "--batch-episodes", "2"]) in (0, 1)  # lockstep batches on the actors
    docs = [json.loads((tmp_path / o / "results.json").read_text()) for o in ("l", "r")]
    assert comparable(docs[0]) == comparable(docs[1])
    with_alerts = [e for e in docs[1]["episodes"] if e["alerts"]]
    assert with_alerts and with_alerts[0]["alerts"][0]["alert"]["message"]  # alerts built on the actor, returned

    import sqlite3

    def archived(folder):
        with sqlite3.connect(folder / "archive.sqlite") as conn:
            return sorted(conn.execute("SELECT episode_key, outcome FROM episodes").fetchall())

    assert archived(tmp_path / "r") == archived(tmp_path / "l") and len(archived(tmp_path / "r")) == EPISODES
