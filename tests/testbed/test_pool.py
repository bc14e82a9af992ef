"""The one pool helper: the same results for any executor, in completion order, and errors that stop the pool."""

from __future__ import annotations

import os

import pytest

from envs.errors import InputError
from testbed.pool import InlineExecutor, ProcessExecutor, check_workers, local_executor, run_pool


def _square(x: int) -> int:
    return x * x


def _fail_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("three")
    return x


def test_every_executor_gives_the_same_results():
    jobs = list(range(6))
    inline: list[int] = []
    run_pool(_square, jobs, 1, inline.append)
    pooled: list[int] = []
    run_pool(_square, jobs, 2, pooled.append)
    explicit: list[int] = []
    run_pool(_square, jobs, 99, explicit.append, executor=InlineExecutor())  # an executor overrides workers
    assert inline == explicit == [x * x for x in jobs] and sorted(pooled) == inline


def test_local_executor_runs_inline_for_one_worker_or_one_job():
    assert isinstance(local_executor(1, 10), InlineExecutor) and isinstance(local_executor(4, 1), InlineExecutor)
    assert isinstance(local_executor(2, 10), ProcessExecutor)


def test_a_failing_job_propagates_and_bad_worker_counts_are_input_errors():
    with pytest.raises(ValueError, match="three"):
        run_pool(_fail_on_three, [1, 2, 3, 4], 1, lambda _: None)
    with pytest.raises(ValueError, match="three"):
        run_pool(_fail_on_three, [1, 2, 3, 4], 2, lambda _: None)
    with pytest.raises(InputError, match="--workers: must be >= 1"):
        check_workers(0)


def _pid_of(x: int) -> tuple[int, int]:
    import os

    return x, os.getpid()


def test_the_calling_process_takes_jobs_while_its_workers_start():
    import os

    done: list[tuple[int, int]] = []
    ProcessExecutor(2).run(_pid_of, list(range(12)), done.append)
    # nothing is warm at first: this process takes the first job itself (the spawned one gets jobs once it is up)
    assert sorted(x for x, _ in done) == list(range(12)) and (0, os.getpid()) in done
    assert len({pid for _, pid in done}) <= 2
    alone: list[tuple[int, int]] = []
    ProcessExecutor(2, participate=False).run(_pid_of, list(range(6)), alone.append)
    assert os.getpid() not in {pid for _, pid in alone} and sorted(x for x, _ in alone) == list(range(6))


def _slow_pid(x: int) -> tuple[int, int]:
    import os
    import time

    time.sleep(0.05)
    return x, os.getpid()


def test_a_kept_pool_serves_later_runs_with_the_same_warm_workers():
    import os

    first: list[tuple[int, int]] = []
    second: list[tuple[int, int]] = []
    with ProcessExecutor(2, participate=False) as executor:
        executor.run(_slow_pid, list(range(4)), first.append)
        pool = executor._kept
        spawned = set(pool._processes)
        executor.run(_slow_pid, list(range(4)), second.append)
        assert executor._kept is pool and set(pool._processes) == spawned  # the same two processes, still up
    assert executor._kept is None  # stopped on leaving the block
    assert sorted(x for x, _ in first) == sorted(x for x, _ in second) == list(range(4))
    assert {p for _, p in first + second} <= spawned and os.getpid() not in spawned


def _torch_on_two_threads(n: int) -> tuple[int, int]:
    import torch

    torch.set_num_threads(2)
    a = torch.ones(256, 256)
    return os.getpid(), int((a @ a)[0, 0]) + n


def test_workers_start_from_a_clean_fork_server_not_from_this_process():
    # a child forked from a process whose OpenMP pool has run hangs in its first parallel region: workers must not
    # be forks of this process (which has just run torch on two threads), but forks of the clean fork server
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    import torch

    from testbed.pool import PRELOAD, prestart_workers, worker_context

    torch.set_num_threads(2)
    torch.ones(512, 512) @ torch.ones(512, 512)
    assert worker_context().get_start_method() == ("forkserver" if "forkserver" in
                                                    multiprocessing.get_all_start_methods() else "spawn")
    assert "testbed.runner" in PRELOAD
    prestart_workers("local", 2)
    prestart_workers("ray", 2)  # nothing for Ray or one worker
    pool = ProcessPoolExecutor(1, mp_context=worker_context())
    try:
        pid, value = pool.submit(_torch_on_two_threads, 1).result(timeout=60)  # a hung worker: TimeoutError
    finally:
        for proc in list(getattr(pool, "_processes", {}).values()):
            proc.kill()  # a hung worker would keep shutdown waiting forever
        pool.shutdown(wait=False, cancel_futures=True)
    assert value == 257 and pid != os.getpid()
    results: list[tuple[int, int]] = []
    with ProcessExecutor(2, participate=False) as ex:
        ex.run(_torch_on_two_threads, [0, 1, 2], results.append)
    assert sorted(v for _, v in results) == [256, 257, 258]


def _surroundings(name: str) -> tuple[str | None, str, bool]:
    return os.environ.get(name), os.getcwd(), os.path.isfile("marker.txt")


def test_workers_see_the_environment_and_folder_of_when_the_pool_starts(monkeypatch, tmp_path):
    # the fork server may have started long before (its children would inherit its environment and folder): a
    # variable set afterwards, as `testbed demo` sets OMP_NUM_THREADS, and the folder relative paths start from
    # must reach the workers as they reached spawned ones
    from testbed.pool import prestart_workers

    prestart_workers("local", 2)
    monkeypatch.setenv("TESTBED_POOL_PROBE", "after the server started")
    (tmp_path / "marker.txt").write_text("here")
    monkeypatch.chdir(tmp_path)
    seen: list[tuple[str | None, str, bool]] = []
    ProcessExecutor(2, participate=False).run(_surroundings, ["TESTBED_POOL_PROBE"] * 2, seen.append)
    assert seen == [("after the server started", str(tmp_path), True)] * 2
