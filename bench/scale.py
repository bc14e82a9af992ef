"""Scale-out: 2 workers against 1 for both executors, Ray's overhead and start-up, and where the local pool's time goes.

    .venv/bin/python bench/scale.py                      # scenarios/ccr.yaml (90 episodes), 3 interleaved repeats
    .venv/bin/python bench/scale.py --quick              # 8 episodes, 1 repeat: checks that everything runs
    .venv/bin/python bench/scale.py --profile            # + the local pool's time breakdown, old pool vs new
    .venv/bin/python bench/scale.py --anticipators ttc-oracle,objects,model:model/checkpoints/default/model.safetensors

Every run goes through the real pieces: :func:`testbed.runner.plan_run`, the executor (:func:`testbed.pool.
make_executor`: the local pool or :class:`testbed.ray_executor.RayExecutor`), and in this process
:func:`testbed.runner.deliver_episode` + the progress file (the parent's writing) for every result. The job is
the runner's own, wrapped to also return where and when it ran (process id, start and end wall-clock times), so
that the compute time per episode and each worker's start-up are measured inside the same runs.

Printed, per anticipator (medians over interleaved repeats; ratios within this process only):

* wall time and episodes per hour for (executor, workers) in (local, ray, ray-kept) x (1, 2), and the 2/1 ratio;
  ``ray`` starts its actors in every run (a fresh executor, as one ``testbed run`` does), ``ray-kept`` is one
  entered executor per worker count whose actors stay up from run to run (as ``testbed search`` keeps them for its
  batches), warmed by one uncounted run;
* episodes per hour per core (1 worker: 3600 / compute seconds per episode) and the anticipator's per-frame cost
  in simulated steps (``testbed.shards.FRAME_COST``: 2 x t(anticipator) / t(ttc-oracle) - 2);
* Ray: start-up (actors up and ready, after ``ray.init``), ``ray.init`` itself, and the overhead per episode
  (scheduling and transfer: the 1-actor run's wall time minus its episodes' compute time, per episode) as a
  fraction of an episode's compute time;
* with ``--cli``: ``testbed run`` itself as fresh processes at each worker count, what a user's shell sees;
* with ``--profile``: for the local pool at 2 workers, the spawned workers' start-up, the compute per process,
  pickled sizes and times of the jobs and results, and the parent's writing — for the pool as it was (2 spawned
  processes, the parent only collecting) and as it is (1 spawned + the parent taking jobs).

``--json PATH`` writes every number measured. The baseline cache is off (both runs of every episode simulate).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import pickle
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")
os.environ.setdefault("PYTHONHASHSEED", "0")
os.environ.setdefault("OMP_NUM_THREADS", "1")  # one torch thread per process, as testbed demo sets it

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from envs.suite import load_suites  # noqa: E402
from testbed.pool import ProcessExecutor, make_executor, prestart_workers, run_pool  # noqa: E402
from testbed.results import RunDir  # noqa: E402
from testbed.runner import RunConfig, deliver_episode, plan_run, produce_episode  # noqa: E402

MODEL = "model:model/checkpoints/default/model.safetensors"


def timed_job(task):
    """The runner's episode job, plus (pid, start, end) wall-clock times of where it ran."""
    start = time.time()
    output = produce_episode(*task)
    return output, os.getpid(), start, time.time()


def one_run(plan, executor, workers: int) -> dict:
    """Run every episode of the plan once; the parent writes each result as testbed run does."""
    timeline: list[tuple[int, float, float]] = []
    parent = {"deliver_s": 0.0}
    with tempfile.TemporaryDirectory(prefix="bench-scale-") as tmp:
        run_dir = RunDir(Path(tmp), {"bench": True}, resume=False)

        def finish(item) -> None:
            t0 = time.perf_counter()
            output, pid, start, end = item
            run_dir.append(deliver_episode(output, run_dir.out))
            timeline.append((pid, start, end))
            parent["deliver_s"] += time.perf_counter() - t0

        tasks = [(job, plan.config, ()) for job in plan.jobs]
        begin = time.time()
        run_pool(timed_job, tasks, workers, finish, executor=executor)
        wall = time.time() - begin
    first = {}
    compute = {}
    for pid, start, end in timeline:
        first[pid] = min(first.get(pid, start), start)
        compute[pid] = compute.get(pid, 0.0) + (end - start)
    return {"wall_s": wall, "episodes": len(timeline), "compute_s": sum(compute.values()),
            "compute_by_pid": compute, "startup_by_pid": {p: t - begin for p, t in first.items()},
            "parent_pid": os.getpid(), "deliver_s": parent["deliver_s"],
            "timings": dict(getattr(executor, "timings", {}) or {})}


def pickling(plan) -> dict:
    """Pickled sizes and times of the jobs the parent sends and the outputs it receives (one of each, measured)."""
    tasks = [(job, plan.config, ()) for job in plan.jobs[:5]]
    t0 = time.perf_counter()
    sizes = [len(pickle.dumps(t)) for t in tasks]
    task_s = (time.perf_counter() - t0) / len(tasks)
    output = produce_episode(*tasks[0])
    t0 = time.perf_counter()
    out_size = len(pickle.dumps(output))
    out_s = time.perf_counter() - t0
    return {"task_bytes": statistics.mean(sizes), "task_pickle_s": task_s, "output_bytes": out_size,
            "output_pickle_s": out_s}


def executor_for(kind: str, workers: int, jobs: int, participate: bool = True):
    if kind == "local-old":
        return ProcessExecutor(workers, participate=False)
    if kind == "local" and workers > 1 and not participate:
        return ProcessExecutor(workers, participate=False)
    return make_executor("ray" if kind == "ray" else "local", workers, jobs)


def bench_anticipator(suites, anticipator: str, args, ray_ok: bool) -> dict:
    config = RunConfig(policy="warning-aeb", anticipator=anticipator, cache_dir=None)
    plan = plan_run(suites, config)
    if args.limit:
        plan = type(plan)(plan.suites, plan.config, plan.jobs[: args.limit])
    kinds = ["local"] + (["ray", "ray-kept"] if ray_ok else [])
    cells = [(k, w) for k in kinds for w in args.workers]
    runs: dict[str, list[dict]] = {f"{k}/{w}": [] for k, w in cells}
    with contextlib.ExitStack() as stack:
        kept = {}
        if ray_ok:  # the kept executors' actors start here, in an uncounted warm-up run each
            from testbed.ray_executor import RayExecutor

            for w in args.workers:
                kept[w] = stack.enter_context(RayExecutor(w))
                one_run(plan, kept[w], w)
        for repeat in range(args.repeats):
            order = cells if repeat % 2 == 0 else list(reversed(cells))  # interleaved, alternating direction
            for kind, workers in order:
                executor = kept[workers] if kind == "ray-kept" else executor_for(kind, workers, len(plan.jobs))
                runs[f"{kind}/{workers}"].append(one_run(plan, executor, workers))
                r = runs[f"{kind}/{workers}"][-1]
                print(f"  {anticipator} {kind}/{workers} run {repeat + 1}: {r['wall_s']:.1f} s, "
                      f"compute {r['compute_s']:.1f} s", flush=True)
    n = len(plan.jobs)
    med = {cell: statistics.median(r["wall_s"] for r in rs) for cell, rs in runs.items()}
    single = runs["local/1"]
    per_episode_s = statistics.median(r["compute_s"] for r in single) / n
    out = {"anticipator": anticipator, "episodes": n, "median_wall_s": med,
           "episodes_per_hour": {c: 3600 * n / w for c, w in med.items()},
           "ratio_2_over_1": {k: med[f"{k}/1"] / med[f"{k}/2"] for k in kinds if f"{k}/2" in med},
           "compute_s_per_episode": per_episode_s, "episodes_per_hour_per_core": 3600 / per_episode_s,
           "runs": runs}
    if ray_ok:
        one = runs["ray/1"]
        over = statistics.median((r["timings"].get("run_s", r["wall_s"]) - r["compute_s"]) / n for r in one)
        kept_over = statistics.median((r["wall_s"] - r["compute_s"]) / n for r in runs["ray-kept/1"])
        out["ray"] = {"startup_s": statistics.median(r["timings"].get("startup_s", float("nan")) for r in one),
                      "kept_startup_s": statistics.median(r["timings"]["startup_s"] for r in runs["ray-kept/1"]),
                      "overhead_s_per_episode": over, "overhead_fraction": over / per_episode_s,
                      "kept_overhead_s_per_episode": kept_over, "kept_overhead_fraction": kept_over / per_episode_s}
    return out


def profile_local(suites, args) -> dict:
    """The local pool at 2 workers, as it was (2 spawned, the parent collecting) and as it is (parent takes jobs)."""
    config = RunConfig(policy="warning-aeb", anticipator="ttc-oracle", cache_dir=None)
    plan = plan_run(suites, config)
    if args.limit:
        plan = type(plan)(plan.suites, plan.config, plan.jobs[: args.limit])
    n = len(plan.jobs)
    result = {"pickling": pickling(plan)}
    for name, participate in (("old: 2 spawned", False), ("new: parent + 1 spawned", True)):
        r = one_run(plan, ProcessExecutor(2, participate=participate), 2)
        me = r["parent_pid"]
        spawned = {p: s for p, s in r["startup_by_pid"].items() if p != me}
        share = {("parent" if p == me else f"spawned {p}"): c for p, c in r["compute_by_pid"].items()}
        ideal = r["compute_s"] / 2
        result[name] = {"wall_s": r["wall_s"], "ideal_s": ideal, "spawned_startup_s": spawned,
                        "compute_by_process": share, "parent_deliver_s": r["deliver_s"], "episodes": n}
    inline = one_run(plan, make_executor("local", 1, n), 1)
    result["inline"] = {"wall_s": inline["wall_s"], "compute_s": inline["compute_s"],
                        "parent_deliver_s": inline["deliver_s"]}
    return result


def print_profile(p: dict) -> None:
    pk = p["pickling"]
    print("\nprofile of the local pool at 2 workers (ttc-oracle):")
    print(f"  pickled per job: {pk['task_bytes'] / 1024:.1f} KiB in {pk['task_pickle_s'] * 1e3:.2f} ms; per result "
          f"{pk['output_bytes'] / 1024:.1f} KiB in {pk['output_pickle_s'] * 1e3:.2f} ms")
    inline = p["inline"]
    print(f"  1 worker (inline): {inline['wall_s']:.1f} s wall, {inline['compute_s']:.1f} s episodes, "
          f"{inline['parent_deliver_s']:.2f} s writing")
    for name in ("old: 2 spawned", "new: parent + 1 spawned"):
        r = p[name]
        startups = ", ".join(f"{s:.1f} s" for s in r["spawned_startup_s"].values())
        shares = ", ".join(f"{k} {v:.1f} s" for k, v in r["compute_by_process"].items())
        print(f"  {name}: {r['wall_s']:.1f} s wall (ideal {r['ideal_s']:.1f} s = episodes / 2), ratio to inline "
              f"{inline['wall_s'] / r['wall_s']:.2f}x; spawned start-up {startups}; episodes by process: {shares}; "
              f"parent writing {r['parent_deliver_s']:.2f} s")


def campaign_table(report: dict, nodes: list[int], cores: int, episodes: int = 100_000) -> None:
    """What a campaign costs on N nodes of ``cores`` cores, from the measured episodes/h/core: one actor per core,
    each episode paying the measured Ray overhead, plus one actor start-up per node (they start in parallel)."""
    print(f"\n{episodes:,}-episode campaign, {cores} cores per node, one Ray actor per core (hours; core-hours):")
    print("| anticipator | core-hours | " + " | ".join(f"{n} node{'s' if n > 1 else ''}" for n in nodes) + " |")
    print("|---" * (2 + len(nodes)) + "|")
    for a in report["anticipators"]:
        per_episode_s = a["compute_s_per_episode"] * (1 + a.get("ray", {}).get("overhead_fraction", 0.0))
        startup_s = a.get("ray", {}).get("startup_s", 0.0) + report.get("ray_init_s", 0.0)
        core_h = episodes * per_episode_s / 3600
        cells = [f"{core_h / (n * cores) + startup_s / 3600:.2f} h" for n in nodes]
        a["campaign_hours"] = dict(zip(map(str, nodes), cells))
        print(f"| {a['anticipator']} | {core_h:.0f} | " + " | ".join(cells) + " |")


def cli_runs(args) -> list[dict]:
    """What a user's shell sees: ``testbed run SUITE --workers W`` as a fresh process each time (Python's start-up,
    the imports and the fork server's start included), interleaved, median wall time per (anticipator, W)."""
    import subprocess

    exe = Path(sys.executable).with_name("testbed")
    rows = []
    for anticipator in args.anticipators.split(","):
        walls: dict[int, list[float]] = {w: [] for w in args.workers}
        for repeat in range(args.repeats):
            for w in args.workers if repeat % 2 == 0 else list(reversed(args.workers)):
                with tempfile.TemporaryDirectory(prefix="bench-scale-cli-") as tmp:
                    cmd = [str(exe), "run", args.suite, "--anticipator", anticipator, "--workers", str(w), "--no-cache",
                           "--no-report", "--no-archive", "--alerts", "none", "--out", tmp]
                    t0 = time.perf_counter()
                    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                    walls[w].append(time.perf_counter() - t0)
                print(f"  cli {anticipator} --workers {w} run {repeat + 1}: {walls[w][-1]:.1f} s", flush=True)
        med = {w: statistics.median(v) for w, v in walls.items()}
        rows.append({"anticipator": anticipator, "median_wall_s": med,
                     "ratio_2_over_1": med[1] / med[2] if 1 in med and 2 in med else None})
    print("\n| testbed run (fresh process) | " + " | ".join(f"--workers {w} [s]" for w in args.workers) + " | 2/1 |")
    print("|---" * (2 + len(args.workers)) + "|")
    for r in rows:
        ratio = "–" if r["ratio_2_over_1"] is None else f"{r['ratio_2_over_1']:.2f}x"
        print(f"| {r['anticipator']} | " + " | ".join(f"{v:.1f}" for v in r["median_wall_s"].values()) + f" | {ratio} |")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="scenarios/ccr.yaml")
    parser.add_argument("--anticipators", default=f"ttc-oracle,{MODEL}")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--limit", type=int, default=0, help="only the first N episodes (0 = all)")
    parser.add_argument("--quick", action="store_true", help="8 episodes, 1 repeat")
    parser.add_argument("--profile", action="store_true", help="the local pool's time breakdown")
    parser.add_argument("--no-ray", action="store_true", help="the local executor only")
    parser.add_argument("--workers", type=lambda t: [int(w) for w in t.split(",")], default=[1, 2],
                        help="worker counts to measure (default 1,2; 1 alone measures episodes/h/core only)")
    parser.add_argument("--nodes", default="1,4,16,64", help="node counts of the 100,000-episode campaign table")
    parser.add_argument("--cores-per-node", type=int, default=16)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--cli", action="store_true",
                        help="also time `testbed run` as fresh processes (start-up included; the whole suite)")
    args = parser.parse_args()
    if args.quick:
        args.limit, args.repeats = args.limit or 8, 1
    prestart_workers("local", max(args.workers))  # as testbed run does first: the fork server imports meanwhile
    import torch

    torch.set_num_threads(1)
    suites = load_suites([args.suite])
    ray_ok = False
    report: dict = {"suite": args.suite, "cpus": os.cpu_count(), "load_avg": os.getloadavg()}
    if not args.no_ray:
        try:
            import ray
        except ImportError:
            print("ray not installed: local executor only")
        else:
            t0 = time.perf_counter()
            # CPU tokens for the kept executors' idle actors (1 + 2) beside a cold run's (2): scheduling tokens only,
            # the machine's cores are shared as in the local runs (an idle actor uses no CPU)
            ray.init(num_cpus=3 * max(args.workers), include_dashboard=False, log_to_driver=False,
                     runtime_env={"env_vars": {"PYTHONPATH": str(ROOT), "SDL_VIDEODRIVER": "offscreen",
                                               "PYTHONHASHSEED": "0", "OMP_NUM_THREADS": "1"}})
            report["ray_init_s"] = time.perf_counter() - t0
            ray_ok = True
    print(f"suite {args.suite}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}"
          + (f", ray.init {report['ray_init_s']:.1f} s" if ray_ok else ""), flush=True)
    report["anticipators"] = [bench_anticipator(suites, a, args, ray_ok) for a in args.anticipators.split(",")]
    base = report["anticipators"][0]
    print("\n| anticipator | episodes | " + " | ".join(f"{c} wall [s]" for c in base["median_wall_s"])
          + " | 2/1 local | 2/1 ray | 2/1 ray kept | episodes/h/core | frame cost [steps] |")
    print("|---" * (6 + len(base["median_wall_s"])) + "|")
    for a in report["anticipators"]:
        cost = 2 * a["compute_s_per_episode"] / base["compute_s_per_episode"] - 2
        a["frame_cost_steps"] = cost
        ratios = a["ratio_2_over_1"]
        print(f"| {a['anticipator']} | {a['episodes']} | " + " | ".join(f"{w:.1f}" for w in a["median_wall_s"].values())
              + (f" | {ratios['local']:.2f}x | " if "local" in ratios else " | – | ")
              + (f"{ratios['ray']:.2f}x | " if "ray" in ratios else "– | ")
              + (f"{ratios['ray-kept']:.2f}x" if "ray-kept" in ratios else "–")
              + f" | {a['episodes_per_hour_per_core']:.0f} | {cost:.2f} |")
    for a in report["anticipators"]:
        if "ray" in a:
            r = a["ray"]
            print(f"ray {a['anticipator']}: actors ready in {r['startup_s']:.1f} s; overhead "
                  f"{r['overhead_s_per_episode'] * 1e3:.0f} ms per episode = {100 * r['overhead_fraction']:.1f} % "
                  f"of an episode; kept actors: ready in {r['kept_startup_s']:.2f} s, a run's wall minus its "
                  f"episodes' compute {r['kept_overhead_s_per_episode'] * 1e3:.0f} ms per episode = "
                  f"{100 * r['kept_overhead_fraction']:.1f} %")
    campaign_table(report, [int(n) for n in args.nodes.split(",")], args.cores_per_node)
    if ray_ok:
        import ray

        ray.shutdown()
    if args.profile:
        report["profile"] = profile_local(suites, args)
        print_profile(report["profile"])
    if args.cli:
        report["cli"] = cli_runs(args)
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, default=str) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
