"""How many worker processes, and the spawned pool."""

from __future__ import annotations

import os

import pytest

from surgpath import workers
from surgpath.errors import SurgpathInputError


def _pid_and_start_method() -> tuple[int, str]:
    import multiprocessing as mp

    return os.getpid(), mp.get_start_method()


@pytest.mark.parametrize(("cores", "expected"), [(1, 1), (2, 2), (16, 2)])
def test_default_workers_follows_the_cores_this_process_may_use(monkeypatch, cores, expected):
    # the machine may have more cores than the process is allowed (taskset, containers)
    monkeypatch.setattr(os, "cpu_count", lambda: 64)
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(range(cores)), raising=False)
    assert workers.usable_cores() == cores
    assert workers.default_workers() == expected


def test_usable_cores_without_affinity_falls_back_to_the_cpu_count(monkeypatch):
    monkeypatch.delattr(os, "sched_getaffinity", raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: None)  # unknown: one core
    assert workers.usable_cores() == 1


@pytest.mark.parametrize("n", [0, -3])
def test_check_workers_refuses_fewer_than_one(n):
    with pytest.raises(SurgpathInputError, match="--workers must be at least 1"):
        workers.check_workers(n)


def test_spawn_pool_runs_tasks_in_other_spawned_processes():
    with workers.spawn_pool(2) as pool:
        seen = [pool.submit(_pid_and_start_method).result() for _ in range(2)]
    assert all(pid != os.getpid() for pid, _ in seen)
    assert {method for _, method in seen} == {"spawn"}
