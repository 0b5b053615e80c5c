"""The constructions of the paper's experiments, in one process or several.

Each row of :func:`surgpath.transfer.experiments.run_experiments` is one construction of a
novice from an expert at one ``b / a``, scored by the guide, the judges and the indicators,
and for some rows the judge's ceiling and more construction seeds. The constructions are
independent and seeded, so they can run in several processes: each worker loads the guide
and the judges from their model folders once, runs its constructions on one torch thread
and sends back the result; the rows are the same as in one process, to the last bit (a
test checks it).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from concurrent.futures import as_completed
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from surgpath.progress import ProgressCallback, report
from surgpath.skill.skillmodel import torch_threads
from surgpath.trajectory import Trajectory
from surgpath.transfer.construct import ConstructionConfig, ConstructionResult, construct_path
from surgpath.transfer.guide import Guide, as_guide
from surgpath.transfer.honesty import evaluate_suggestion, percent_change
from surgpath.transfer.judge import as_judge
from surgpath.transfer.judge import score as judge_score
from surgpath.transfer.reference import build_reference
from surgpath.workers import spawn_pool

#: Seed of the first random control of every evaluation (the others: ``+1, +2 ...``).
CONTROL_SEED = 0


@dataclass(frozen=True)
class ConstructionTask:
    """One construction of the experiments and what is measured on it.

    Attributes
    ----------
    key : str
        ``novice<expert@ratio``: rows with the same key share one construction.
    novice, expert : Trajectory
    ratio : float
        ``b / a``.
    ceiling : bool
        Also measure the primary judge's ceiling (:func:`judge_ceiling`).
    seed_repeats : int
        This many more constructions with the seeds ``seed + 1 ...``, scored by the primary
        judge (:func:`construction_seed_gains`).
    """

    key: str
    novice: Trajectory
    expert: Trajectory
    ratio: float
    ceiling: bool = False
    seed_repeats: int = 0


@dataclass
class ConstructionOutcome:
    """What one :class:`ConstructionTask` gave."""

    result: ConstructionResult
    evaluation: dict[str, Any]
    ceiling_pct: float | None = None
    seed_gains: list[float] = field(default_factory=list)
    seconds: float = 0.0


def construction_seed_gains(
    guide: Guide | Any,
    judge: Any,
    novice: Trajectory,
    reference: Any,
    config: ConstructionConfig,
    repeats: int,
) -> list[float]:
    """The judge's improvement (percent) for constructions with seeds ``config.seed + 1 ...``.

    Parameters
    ----------
    guide : Guide or SkillModel
    judge : judge
        Scored with :func:`surgpath.transfer.judge.score`, as the rows' judges are.
    novice : Trajectory
    reference : ExpertReference
    config : ConstructionConfig
        Everything but the seed.
    repeats : int
        Number of further seeds.

    Returns
    -------
    list of float
        One improvement per seed, in seed order.
    """
    g = as_guide(guide)
    before = judge_score(judge, novice)
    out = []
    for k in range(1, int(repeats) + 1):
        res = construct_path(g, novice, reference, replace(config, seed=config.seed + k))
        out.append(percent_change(before, judge_score(judge, res.path)))
    return out


def judge_ceiling(
    judge: Any, novice: Trajectory, expert: Trajectory, config: ConstructionConfig
) -> float | None:
    """How far a judge lets any suggestion move it: the judge as its own guide (a ceiling).

    The construction of ``config`` with the judge's network as the guide and its own
    reference of ``expert``; the judge's improvement in percent on that path. Not a
    verdict (the optimiser then sees the judge): where it is near 0, no suggestion the
    construction can reach at this b/a (path space, deviation budget, the decision loss's
    hold) moves this judge, so its 0 % on a real suggestion says nothing either way.

    Parameters
    ----------
    judge : judge
        Anything :func:`surgpath.transfer.judge.as_judge` takes.
    novice : Trajectory
        The novice trial.
    expert : Trajectory
        The expert trial the reference is built from.
    config : ConstructionConfig
        The construction settings (its ratio included).

    Returns
    -------
    float or None
        None for a judge that does not read positions (its network cannot guide a path).
    """
    try:
        jm = as_judge(judge)
    except TypeError:
        return None
    if jm.kind != "position":
        return None
    guide = as_guide(jm.model, name="judge_as_guide")
    res = construct_path(guide, novice, build_reference(guide, [expert]), config)
    return percent_change(jm.score(novice), jm.score(res.path))


def run_task(
    guide: Guide,
    judges: Mapping[str, Any],
    task: ConstructionTask,
    base: ConstructionConfig,
    n_controls: int,
    references: dict[str, Any],
) -> ConstructionOutcome:
    """Run one task: construct, evaluate, and the ceiling and seed repeats it asks for.

    ``references`` caches the expert references by trial id (filled here). Everything runs
    on one torch thread, as in a worker process: a reduction split over two threads rounds
    differently, and the rows must not depend on where they were computed.

    Parameters
    ----------
    guide : Guide
        The guide of the construction.
    judges : mapping of str to judge
        The judges of the evaluation; the first one is the primary judge (ceiling, seed
        repeats).
    task : ConstructionTask
        Novice, expert, ratio and what else to measure.
    base : ConstructionConfig
        The construction settings; its ratio is replaced by the task's.
    n_controls : int
        Random controls per evaluation (:func:`~surgpath.transfer.honesty.evaluate_suggestion`).
    references : dict
        The cache of expert references by trial id.

    Returns
    -------
    ConstructionOutcome
    """
    with torch_threads():
        t0 = time.perf_counter()
        eid = task.expert.trial_id
        if eid not in references:
            references[eid] = build_reference(guide, [task.expert])
        cfg = replace(base, ratio=task.ratio)
        res = construct_path(guide, task.novice, references[eid], cfg, progress=None)
        ev = evaluate_suggestion(
            guide,
            judges,
            task.novice,
            res.path,
            n_controls=n_controls,
            seed=CONTROL_SEED,
            warp=res.warp,
            band_edges=res.config.band_edges,
            warp_cutoff_hz=res.config.warp_cutoff_hz,
        )
        first = next(iter(judges.values()), None)
        ceiling, gains = None, []
        if first is not None and task.ceiling:
            ceiling = judge_ceiling(first, task.novice, task.expert, cfg)
        if first is not None and task.seed_repeats > 0:
            gains = construction_seed_gains(
                guide, first, task.novice, references[eid], cfg, task.seed_repeats
            )
        return ConstructionOutcome(res, ev, ceiling, gains, time.perf_counter() - t0)


_WORKER: dict[str, Any] = {}


def _init_worker(guide_dir: str, judge_dirs: dict[str, str]) -> None:
    """Load the guide and the judges once per worker process (one torch thread)."""
    import torch

    from surgpath.skill.store import load_model
    from surgpath.transfer.judge import load_judge

    torch.set_num_threads(1)
    _WORKER["guide"] = as_guide(load_model(guide_dir))
    # named by their keys, as run_experiments names them in the caller's process
    _WORKER["judges"] = {name: load_judge(path, name=name) for name, path in judge_dirs.items()}
    _WORKER["references"] = {}


def _worker_task(
    task: ConstructionTask, base: ConstructionConfig, n_controls: int
) -> ConstructionOutcome:
    return run_task(
        _WORKER["guide"], _WORKER["judges"], task, base, n_controls, _WORKER["references"]
    )


def run_tasks(
    tasks: Sequence[ConstructionTask],
    base: ConstructionConfig,
    n_controls: int,
    guide: Guide | None = None,
    judges: Mapping[str, Any] | None = None,
    workers: int = 1,
    model_dirs: tuple[str | Path, Mapping[str, str | Path]] | None = None,
    progress: ProgressCallback | None = None,
) -> dict[str, ConstructionOutcome]:
    """Run every task, in this process or in ``workers`` spawned ones.

    Parameters
    ----------
    tasks : sequence of ConstructionTask
        Distinct keys.
    base : ConstructionConfig
        Everything but the ratio.
    n_controls : int
        Random controls per construction.
    guide, judges : optional
        The models, for ``workers == 1``.
    workers : int
        Processes; above 1 the models come from ``model_dirs``.
    model_dirs : (guide folder, {judge name: folder}), optional
        Where the workers load the models from (required for ``workers > 1``).
    progress : callable, optional
        ``progress(done, total, message)`` as tasks finish.

    Returns
    -------
    dict of str to ConstructionOutcome
        By task key.
    """
    out: dict[str, ConstructionOutcome] = {}
    total = len(tasks)

    def label(t: ConstructionTask) -> str:
        return f"{t.novice.trial_id} from {t.expert.trial_id} b/a={t.ratio:g}"

    if workers <= 1 or total <= 1:
        if guide is None:
            raise ValueError("run_tasks in one process needs the guide")
        references: dict[str, Any] = {}
        for i, t in enumerate(tasks):
            report(progress, i, total, label(t))
            out[t.key] = run_task(guide, judges or {}, t, base, n_controls, references)
        return out
    if model_dirs is None:
        raise ValueError("run_tasks in several processes needs the models' folders")
    guide_dir, judge_dirs = model_dirs
    # the tasks with more constructions first, so that no worker is left with one at the end
    order = sorted(tasks, key=lambda t: -(1 + int(t.ceiling) + t.seed_repeats))
    report(progress, 0, total, f"{min(workers, total)} processes")
    with spawn_pool(
        min(workers, total),
        initializer=_init_worker,
        initargs=(str(guide_dir), {k: str(v) for k, v in judge_dirs.items()}),
    ) as pool:
        futures = {pool.submit(_worker_task, t, base, n_controls): t for t in order}
        try:
            for f in as_completed(futures):
                t = futures[f]
                out[t.key] = f.result()
                report(progress, len(out), total, label(t))
        except BaseException:
            for f in futures:  # the first failure ends the run: drop what has not started
                f.cancel()
            raise
    return out
