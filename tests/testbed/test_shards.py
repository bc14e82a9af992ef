"""CI shards: the cost-balanced split, and ``testbed merge`` giving back the unsharded run or refusing with exit 2."""

from __future__ import annotations

import json
import sqlite3
import xml.etree.ElementTree as ET
from types import SimpleNamespace

import pytest
from shard_support import EPISODES, comparable, write_scale_suite

from envs.errors import InputError
from envs.suite import load_suites
from testbed.cli import main
from testbed.runner import plan_episodes
from testbed.shards import FRAME_COST, Shard, assign, episode_cost, frame_cost, shard_positions


def test_shard_parsing():
    assert Shard.parse("2/4") == Shard(2, 4) and str(Shard.parse(" 1 / 1 ")) == "1/1"
    for bad in ("0/3", "4/3", "1/0", "2", "a/b", "1/2/3"):
        with pytest.raises(InputError, match="--shard"):
            Shard.parse(bad)


def test_longest_first_to_the_least_loaded_shard():
    # by hand: 8→s0; 7→s1; 6→s2; 5→s2 (6 < 7 < 8); 4→s1 (7 < 8 < 11); 3→s0 (8 < 11 = 11); 2→s0 (11 = 11 = 11: lowest)
    assert assign([5, 8, 2, 7, 4, 6, 3], 3) == [2, 0, 0, 1, 1, 2, 0]
    # equal costs: dealt round-robin in plan order
    assert assign([1.0] * 5, 2) == [0, 1, 0, 1, 0]
    assert assign([3.0], 4) == [0]


def test_episode_cost_is_steps_times_per_step_cost():
    job = SimpleNamespace(scenario=SimpleNamespace(duration_s=3.0, fps=20))
    assert episode_cost(job, 0.0) == 60 * 2.0 and episode_cost(job, 6.0) == 60 * 8.0
    assert frame_cost("ttc-oracle:ttc0_s=2") == FRAME_COST["ttc-oracle"]
    assert frame_cost("model:x.safetensors,threshold=0.4") == FRAME_COST["model"]
    assert frame_cost("objects") == FRAME_COST["objects"] and frame_cost("unknown-thing") == FRAME_COST["model"]


def test_shards_partition_the_plan_deterministically(tmp_path):
    jobs = plan_episodes(load_suites([str(write_scale_suite(tmp_path))]))
    parts = [shard_positions(jobs, "ttc-oracle", Shard(i, 3)) for i in (1, 2, 3)]
    assert sorted(p for part in parts for p in part) == list(range(EPISODES))
    assert parts == [shard_positions(jobs, "ttc-oracle", Shard(i, 3)) for i in (1, 2, 3)]
    # the plan: ccrs-30 (60 steps), ccrs-50 (60), follow (40), fcw@t0..t2 (80 each): the three trials first, one
    # per shard; then ccrs-30 and ccrs-50 (all tied at 80: lowest shard first); follow to the third
    assert parts == [[0, 3], [1, 4], [2, 5]]


def _run(args, capsys=None) -> int:
    return main(["run", *map(str, args), "--policy", "ttc-aeb", "--no-cache", "--no-report"])


@pytest.fixture(scope="module")
def sharded(tmp_path_factory):
    """The small suite unsharded and as shards 1/3, 2/3, 3/3."""
    root = tmp_path_factory.mktemp("shards")
    suite = write_scale_suite(root)
    assert _run([suite, "--out", root / "full"]) in (0, 1)
    for i in (1, 2, 3):
        assert _run([suite, "--out", root / f"s{i}", "--shard", f"{i}/3"]) in (0, 1)
    return SimpleNamespace(root=root, suite=suite)


def test_merged_shards_equal_the_unsharded_run(sharded):
    root = sharded.root
    shard_docs = [json.loads((root / f"s{i}" / "results.json").read_text()) for i in (1, 2, 3)]
    assert [len(d["episodes"]) for d in shard_docs] == [2, 2, 2] and all(d["shard"]["count"] == 3 for d in shard_docs)
    rc = main(["merge", *(str(root / f"s{i}") for i in (3, 1, 2)), "--out", str(root / "merged")])
    full = json.loads((root / "full" / "results.json").read_text())
    merged = json.loads((root / "merged" / "results.json").read_text())
    assert rc == (0 if full["summary"]["overall"]["all_passed"] else 1)
    assert "shard" not in merged and comparable(merged) == comparable(full)
    assert [v["trials"] for v in merged["summary"]["nhtsa_fcw"]] == [3]  # the FCW trials came from several shards
    assert json.loads((root / "merged" / "run.json").read_text()) == json.loads((root / "full" / "run.json").read_text())
    for name in ("junit.xml",):
        a, b = ET.parse(root / "full" / name).getroot(), ET.parse(root / "merged" / name).getroot()
        assert ET.tostring(a) == ET.tostring(b)
    assert sorted(p.name for p in (root / "merged" / "episodes").iterdir()) == sorted(
        p.name for p in (root / "full" / "episodes").iterdir())
    for p in (root / "full" / "episodes").iterdir():
        assert (root / "merged" / "episodes" / p.name).read_bytes() == p.read_bytes()

    def archived(folder):
        with sqlite3.connect(folder / "archive.sqlite") as conn:
            return sorted(conn.execute("SELECT episode_key, outcome FROM episodes").fetchall())

    assert archived(root / "merged") == archived(root / "full") and len(archived(root / "full")) == EPISODES


def test_merge_refuses_missing_overlapping_and_foreign_shards(sharded, capsys):
    root = sharded.root

    def refused(*args) -> str:
        capsys.readouterr()
        assert main(["merge", *map(str, args), "--out", str(root / "bad"), "--no-report"]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("error: ") and "\n" not in err and "Traceback" not in err
        return err

    assert "missing shard 2/3" in refused(root / "s1", root / "s3")
    assert "overlapping shards: shard 1/3" in refused(root / "s1", root / "s1", root / "s2", root / "s3")
    assert "not a sharded run" in refused(root / "full", root / "s1")
    assert _run([sharded.suite, "--out", root / "seed1", "--shard", "2/3", "--seed", "1"]) in (0, 1)
    err = refused(root / "s1", root / "seed1", root / "s3")
    assert "seed1" in err and "seed" in err and "different plan" in err
    assert _run([sharded.suite, "--out", root / "four", "--shard", "2/4"]) in (0, 1)
    assert "different plan" in refused(root / "s1", root / "four", root / "s3")
    assert not (root / "bad" / "results.json").exists()
