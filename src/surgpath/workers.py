"""Worker processes: how many to start, and a pool of fresh interpreters.

The demo's trainings and the experiments' constructions are independent and seeded, so they
run in several processes. Each worker is a *spawned* interpreter (no forked torch or Qt
state) and runs its work on one torch thread, so the results do not depend on how many
workers there are.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

__all__ = ["default_workers", "spawn_pool", "usable_cores"]


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity where the system has one).

    Returns
    -------
    int
        At least 1. ``os.cpu_count()`` counts the machine's cores, which in a container or
        under ``taskset`` can be more than the process is allowed to use.

    Examples
    --------
    >>> usable_cores() >= 1
    True
    """
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def default_workers() -> int:
    """Processes to train and construct in by default: two with two usable cores, else one.

    Two was measured on the project's 2-core machine (quick demo 127 s against 170 s with
    one); the demo has three trainings, so more would not help them.

    Returns
    -------
    int
        1 or 2.

    Examples
    --------
    >>> default_workers() in (1, 2)
    True
    """
    return 2 if usable_cores() >= 2 else 1


def check_workers(workers: int) -> int:
    """``workers`` if it is at least 1, else a :class:`~surgpath.errors.SurgpathInputError`.

    Parameters
    ----------
    workers : int
        A requested number of processes (e.g. ``--workers``).

    Returns
    -------
    int
        ``workers``.

    Examples
    --------
    >>> check_workers(2)
    2
    """
    from surgpath.errors import SurgpathInputError

    if workers < 1:
        raise SurgpathInputError(f"--workers must be at least 1, got {workers}")
    return workers


def spawn_pool(
    workers: int,
    initializer: Callable[..., Any] | None = None,
    initargs: tuple[Any, ...] = (),
) -> ProcessPoolExecutor:
    """A process pool of ``workers`` freshly spawned interpreters.

    Parameters
    ----------
    workers : int
        Number of processes (>= 1).
    initializer : callable, optional
        Run once in each worker before its first task (e.g. to load models).
    initargs : tuple
        The arguments of ``initializer``.

    Returns
    -------
    ProcessPoolExecutor
        Use it as a context manager. A script that starts one must guard its main code with
        ``if __name__ == "__main__":``, since each worker re-imports the main module.
    """
    return ProcessPoolExecutor(
        max_workers=workers,
        mp_context=mp.get_context("spawn"),
        initializer=initializer,
        initargs=initargs,
    )
