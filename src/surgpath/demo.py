"""The whole chain, end to end, on the embedded synthetic data.

generate (synthetic capsulorhexis trials) -> train the guide (CNN-FFT) with a LOUO report ->
train independent judges (FCN on positions and on velocities, other seed, other surgeons) ->
construct suggested paths (the paper's experiments a-c) -> render and track a synthetic video ->
``report.html``. Everything is seeded; parameters and library versions are saved beside the
outputs (``demo.json``).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import (
    atomic_write_json,
    check_folder_kind,
    check_output_path,
    library_versions,
    read_marked_json,
    some_names,
)
from surgpath.progress import ProgressCallback
from surgpath.trajectory import Trajectory
from surgpath.workers import spawn_pool

if TYPE_CHECKING:
    from surgpath.skill import SkillNetConfig, TrainConfig


@dataclass(frozen=True)
class DemoConfig:
    """Sizes of the demo run (:meth:`quick` is the 2.5-minute version).

    Parameters
    ----------
    n_trials : int
        Synthetic trials (split over ``n_subjects`` surgeons).
    n_subjects : int
        Synthetic surgeons.
    epochs : int
        Training epochs of the guide (early stopping may end sooner).
    guide_members : int
        FFT-CNNs in the guide, each trained on its own (seeds ``seed`` to ``seed + n - 1``,
        ``TrainConfig(members_training="separate")``); the path follows their averaged
        verdict and all their hidden maps. One network's suggestion depended on its training
        seed (demo novice, b/a 5, position judge: +25.6 % with seed 0, +33.6 % with seed 7);
        three trained side by side +33.6 to +38.2 % over three seeds (mean +35.6 %), three
        trained separately +32.1 to +49.9 % over six (mean +41.5 %;
        ``benchmarks/results/transfer.md``, sessions 6 and 7).
        A construction takes about twice one network's time.
    judge_trials, judge_subjects, judge_epochs : int
        The judge's independent cohort (other synthetic surgeons) and its training epochs.
    judge_members : int
        Networks per judge, trained side by side and averaged: one network's verdict on a
        suggestion depended on its training seed (the position judge of seed 1 gave the
        demo novice's b/a-5 suggestion +41 %, two more seeds -7 % each; an average of three
        seeds +3 %), an average of several is a steadier instrument.
    protocol : str
        Cross-validation protocol reported for the guide (``louo``, ``kfold``, ``none``).
    ratios : tuple of float
        ``b / a`` of experiment (a).
    steps : int
        Adam steps per construction.
    n_controls : int
        Random controls per construction.
    extra_novices : int
        Experiment (e): other novice surgeons transferred at b/a 5 and 100 (one novice is
        weak evidence; the summary's ``e_novices_<ratio>`` are means over all of them).
    seed_repeats : int
        Experiment (a) at b/a 5 and 100 is constructed this many more times with other
        construction seeds, scored by the position judge (the spread of one run's figure).
    video_seconds : float
        Length of the rendered microscope video (0 skips the tracking part).
    seed : int
        Master seed.
    """

    n_trials: int = 40
    n_subjects: int = 8
    epochs: int = 30
    guide_members: int = 3
    judge_trials: int = 96
    judge_subjects: int = 16
    judge_epochs: int = 60
    judge_members: int = 3
    protocol: str = "louo"
    ratios: tuple[float, ...] = (1.5, 5.0, 100.0)
    steps: int = 300
    n_controls: int = 5
    extra_novices: int = 2
    seed_repeats: int = 2
    video_seconds: float = 8.0
    seed: int = 0

    @classmethod
    def quick(cls, seed: int = 0) -> DemoConfig:
        """A faster configuration (about 2.5 minutes on 2 cores) whose verdicts mean something.

        Same data and judges as the full demo (smaller judges and 6 surgeons gave a guide
        whose cross-validation was below chance and a position judge that responded to
        nothing); fewer guide epochs, k-fold by surgeon instead of leave-one-user-out, half the Adam
        steps, fewer controls, no extra novices, a shorter video.

        Parameters
        ----------
        seed : int
            The demo's seed.

        Returns
        -------
        DemoConfig
        """
        return cls(
            epochs=20,
            protocol="kfold",
            steps=150,
            n_controls=3,
            extra_novices=0,
            seed_repeats=0,
            video_seconds=4.0,
            seed=seed,
        )


@dataclass
class DemoResult:
    """Where the demo put its outputs, and its headline numbers."""

    out_dir: Path
    report: Path
    summary: dict[str, Any]
    seconds: float
    novice_path: Path | None = None
    expert_path: Path | None = None
    video: Path | None = None
    # the pupil and tool boxes of the video's frame 0, "X,Y,W,H" in whole pixels (rounded
    # from its ground truth), for the `surgpath track` command a user would type
    video_boxes: tuple[str, str] | None = None
    # whether the video's tracked path is at least one guide window long (a suggestion for
    # it can be made; the quick demo's 4 s video is shorter than the 4.27 s window)
    video_suggestable: bool = False


Stage = Callable[[str], ProgressCallback]


JUDGE_COHORT_SEED = 101

DEMO_FORMAT = "surgpath-demo"
"""The ``format`` of ``demo.json``, the mark of a demo's output folder."""


def check_demo_folder(path: str | Path) -> Path:
    """Refuse, before any work, a ``--out`` that is not new, empty or an earlier demo output.

    The demo writes its folders (``data``, ``guide``, ``judge``, ``judge_velocity``,
    ``experiments``, ``video``) and files (``report.html``, ``demo.json``) into the folder,
    replacing those of an earlier run; a data set, a model or a folder of a user's files
    given as ``--out`` by mistake would lose them. An earlier demo output is recognised by
    its ``demo.json``, written first (``format`` :data:`DEMO_FORMAT`, also by a run that was
    interrupted) or, by a demo of before the mark, with its ``config`` and ``command``.

    Parameters
    ----------
    path : str or Path
        The output folder.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    SurgpathInputError
        An empty name, a path that cannot be written as a folder
        (:func:`surgpath.io_utils.check_output_path`), a file, or a non-empty folder that
        is not a demo's output.
    """
    if not str(path).strip():
        raise SurgpathInputError("--out must name a folder, got an empty name")
    dest = check_output_path(path, folder=True)
    return check_folder_kind(dest, "surgpath demo output", _not_a_demo_folder)


def _not_a_demo_folder(dest: Path, entries: list[str]) -> str:
    """Why ``dest`` is not a demo's output folder (empty: it is one)."""
    marker = dest / "demo.json"
    if not marker.is_file() or marker.is_symlink():
        return f"no demo.json; it holds {some_names(entries)}"
    info, why = read_marked_json(marker, DEMO_FORMAT)
    if info is None:
        return f"its demo.json {why}"
    if why:  # written before the mark: a demo's record
        command = info.get("command")
        if not (
            isinstance(info.get("config"), dict)
            and isinstance(command, str)
            and command.startswith("surgpath demo")
        ):
            return f"its demo.json {why}"
    return ""


def guide_recipe(cfg: DemoConfig, members: int | None = None) -> tuple[SkillNetConfig, TrainConfig]:
    """The demo guide's network and training configuration.

    Parameters
    ----------
    cfg : DemoConfig
        ``guide_members`` and ``epochs`` are used.
    members : int, optional
        Number of FFT-CNNs averaged (default ``cfg.guide_members``).

    Returns
    -------
    (SkillNetConfig, TrainConfig)
        The paper's CNN-FFT, trained with noise and smoothing augmentation (so that its
        gradients are meaningful for the path optimiser); the members of an ensemble each
        on their own (``members_training="separate"``).
    """
    from surgpath.skill import SkillNetConfig, TrainConfig

    n = cfg.guide_members if members is None else int(members)
    net = SkillNetConfig(arch="fftcnn", members=n)
    train = TrainConfig(
        epochs=cfg.epochs, noise_std=0.05, smooth_prob=0.3, members_training="separate"
    )
    return net, train


def judge_cohort(cfg: DemoConfig) -> list[Trajectory]:
    """An independent cohort of synthetic surgeons for the judge (ids prefixed ``J``).

    Parameters
    ----------
    cfg : DemoConfig
        ``judge_trials``, ``judge_subjects`` and ``seed`` are used.

    Returns
    -------
    list of Trajectory
        Trials of other surgeons than the demo's (other dataset seed), labelled.
    """
    from surgpath.data.synthetic import generate_dataset

    cohort = generate_dataset(
        n_trials=cfg.judge_trials,
        seed=cfg.seed + JUDGE_COHORT_SEED,
        n_subjects=cfg.judge_subjects,
    )
    return [t.with_meta(trial_id=f"J{t.trial_id}", subject=f"J{t.subject}") for t in cohort]


JUDGES = (("judge", "position"), ("judge_velocity", "velocity"))
"""The demo's independent judges: name and input."""


def _fit_guide(out: Path, cfg: DemoConfig, stage: Stage) -> dict[str, Any]:
    """The guide: its cross-validation report, then the final fit, saved to ``out/guide``."""
    from surgpath.data.labels import binary_labels
    from surgpath.skill.baseline import named_baselines
    from surgpath.skill.store import save_model
    from surgpath.skill.train import run_protocol, train_model
    from surgpath.trajectory import read_dataset

    trajs, y = binary_labels(read_dataset(out / "data"))
    guide_cfg, guide_train = guide_recipe(cfg)
    guide_report = run_protocol(
        trajs,
        y,
        cfg.protocol,
        config=guide_cfg,
        seed=cfg.seed,
        train_config=guide_train,
        k=4,
        progress=stage(f"guide {cfg.protocol.upper()} cross-validation"),
    )
    guide_report["baselines"] = named_baselines(trajs, y, cfg.protocol, k=4, seed=cfg.seed)
    guide = train_model(
        trajs,
        y,
        config=guide_cfg,
        seed=cfg.seed,
        train_config=guide_train,
        progress=stage("guide final fit"),
    )
    save_model(guide, out / "guide", report=guide_report)
    return guide_report


def _fit_judge(out: Path, cfg: DemoConfig, name: str, kind: str, stage: Stage) -> None:
    """One judge (other architecture, other seed, the independent cohort), saved."""
    from surgpath.transfer.judge import save_judge, train_judge

    j = train_judge(
        judge_cohort(cfg),
        kind=kind,
        seed=cfg.seed + 1,
        epochs=cfg.judge_epochs,
        members=cfg.judge_members,
        name=name,
        progress=stage(f"{name} fit (FCN on {kind}, independent cohort)"),
    )
    save_judge(j, out / name)


class _QueueProgress:
    """A progress callback that sends ``(stage, done, total, message)`` to a queue."""

    def __init__(self, queue: Any, name: str) -> None:
        self.queue, self.name = queue, name

    def __call__(self, done: int, total: int, message: str = "") -> None:
        self.queue.put((self.name, done, total, message))


def _timed(task: tuple[Any, ...], stage: Stage) -> tuple[str, float, Any]:
    """Run one training task of :func:`train_demo_models`: its key, seconds and result."""
    key, fn, args = task
    t = time.perf_counter()
    out = fn(*args, stage=stage)
    return key, round(time.perf_counter() - t, 2), out


def _run_task(task: tuple[Any, ...], queue: Any) -> tuple[str, float, Any]:
    """:func:`_timed` in a worker process, its progress sent to ``queue`` (if any)."""
    return _timed(task, lambda name: None if queue is None else _QueueProgress(queue, name))


def train_demo_models(
    out: Path, cfg: DemoConfig, workers: int = 1, stage: Stage | None = None
) -> tuple[dict[str, Any], dict[str, float]]:
    """Train the guide and the judges from ``out / "data"`` and save them under ``out``.

    The three trainings are independent (each seeded on its own; a judge trained alone in
    a fresh process has the same weights to the last bit as in a run after the guide), so
    with ``workers`` > 1 they run in that many processes (each on one torch thread) and
    the saved models are the same as with one.

    Parameters
    ----------
    out : Path
        The demo folder (``data`` written; ``guide``, ``judge``, ``judge_velocity`` are
        written).
    cfg : DemoConfig
    workers : int
        Processes (1: in this process, one after the other).
    stage : callable, optional
        As for :func:`run_demo` (the workers' progress is forwarded to it).

    Returns
    -------
    guide_report : dict
        The guide's cross-validation report.
    seconds : dict of str to float
        Each training's own duration (``guide``, then each judge's name).
    """
    tasks = [("guide", _fit_guide, (out, cfg))]
    tasks += [(name, _fit_judge, (out, cfg, name, kind)) for name, kind in JUDGES]
    done: dict[str, tuple[float, Any]] = {}
    if workers <= 1:
        for task in tasks:
            key, sec, res = _timed(task, lambda name: None if stage is None else stage(name))
            done[key] = (sec, res)
    else:
        import multiprocessing as mp

        with mp.get_context("spawn").Manager() as manager:
            queue = manager.Queue() if stage is not None else None
            bars: dict[str, ProgressCallback | None] = {}

            def forward() -> None:
                while True:
                    msg = queue.get()
                    if msg is None:
                        return
                    name, d, total, text = msg
                    if name not in bars:
                        bars[name] = stage(name)
                    if bars[name] is not None:
                        bars[name](d, total, text)

            listener = None if queue is None else threading.Thread(target=forward, daemon=True)
            if listener is not None:
                listener.start()
            try:
                with spawn_pool(workers) as pool:
                    futures = [pool.submit(_run_task, task, queue) for task in tasks]
                    for f in futures:
                        key, sec, res = f.result()
                        done[key] = (sec, res)
            finally:
                if listener is not None:
                    queue.put(None)
                    listener.join()
    return done["guide"][1], {key: sec for key, (sec, _) in done.items()}


def run_demo(
    out_dir: str | Path,
    config: DemoConfig | None = None,
    stage: Stage | None = None,
    workers: int = 1,
) -> DemoResult:
    """Run the whole chain and write ``report.html`` into ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
        Output folder: new, empty or an earlier demo's (:func:`check_demo_folder`; its
        outputs are replaced).
    config : DemoConfig, optional
        Sizes; default is the full demo.
    stage : callable, optional
        ``stage(name) -> ProgressCallback``: called at each stage to get a progress
        callback (the CLI shows a bar per stage).
    workers : int
        Processes the guide and the judges are trained in, then the suggested paths are
        constructed in (default 1; ``surgpath demo`` uses
        :func:`surgpath.workers.default_workers`); the results do not depend on it. Above 1
        the workers are *spawned*: a script that calls this with ``workers > 1`` must guard
        its top level with ``if __name__ == "__main__":``, as for any spawned process.

    Returns
    -------
    DemoResult

    Raises
    ------
    SurgpathInputError
        A negative seed, or ``out_dir`` is not new, empty or a demo's output folder.
    """
    from surgpath.data.labels import binary_labels
    from surgpath.data.synthetic import check_seed, write_synthetic_dataset
    from surgpath.report.reports import build_demo_report
    from surgpath.skill.metrics_eval import binary_scores
    from surgpath.trajectory import read_dataset
    from surgpath.transfer.construct import ConstructionConfig
    from surgpath.transfer.experiments import run_experiments
    from surgpath.transfer.judge import load_judge

    cfg = config or DemoConfig()
    check_seed(cfg.seed)
    workers = max(1, int(workers))
    out = check_demo_folder(out_dir)  # before any work: never over other files
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    quick = cfg == DemoConfig.quick(seed=cfg.seed)
    command = (
        f"surgpath demo{' --quick' if quick else ''} --seed {cfg.seed} "
        f"--workers {workers} --out {out}"
    )
    # first: the folder is a demo's from now on, also if this run is interrupted
    atomic_write_json(
        out / "demo.json",
        {"format": DEMO_FORMAT, "status": "running", "command": command, "config": asdict(cfg)},
    )

    def cb(name: str) -> ProgressCallback | None:
        return stage(name) if stage is not None else None

    timings: dict[str, float] = {}

    def tick(name: str, start: float) -> float:
        now = time.perf_counter()
        timings[name] = round(now - start, 2)
        return now

    # 1. data
    t = time.perf_counter()
    write_synthetic_dataset(
        out / "data",
        n_trials=cfg.n_trials,
        seed=cfg.seed,
        n_subjects=cfg.n_subjects,
        progress=cb("generating synthetic trials"),
    )
    trajs = read_dataset(out / "data")
    trajs, y = binary_labels(trajs)
    t = tick("data", t)

    # 2-3. the guide (the paper's CNN-FFT, noise/smoothing-augmented for meaningful
    #      gradients) and the judges (other architecture, other seed, an independent cohort
    #      of surgeons, never the transferred trials), side by side in `workers` processes
    guide_report, train_seconds = train_demo_models(out, cfg, workers, stage)
    judges = {name: load_judge(out / name) for name, _ in JUDGES}
    # each judge's competence on the demo's own trials
    judge_competence = {
        name: binary_scores(y, np.array([j.score(tr) for tr in trajs]))
        for name, j in judges.items()
    }
    timings["guide"] = train_seconds["guide"]
    timings["judge"] = round(sum(train_seconds[name] for name, _ in JUDGES), 2)
    t = tick("training_wall", t)

    # 4. the paper's experiments
    results = run_experiments(
        out / "guide",
        {name: out / name for name, _ in JUDGES},
        trajs,
        out / "experiments",
        ratios=cfg.ratios,
        progress=cb("constructing suggested paths"),
        config=ConstructionConfig(steps=cfg.steps, seed=cfg.seed),
        n_controls=cfg.n_controls,
        name="synthetic",
        extra_novices=cfg.extra_novices,
        seed_repeats=cfg.seed_repeats,
        workers=workers,
    )
    t = tick("experiments", t)

    # 5. tracking: a rendered microscope video, tracked and scored against its ground truth
    tracking: dict[str, Any] | None = None
    if cfg.video_seconds > 0:
        tracking = _tracking_stage(out / "video", cfg, cb("rendering and tracking a video"))
        t = tick("tracking", t)

    record = {
        "format": DEMO_FORMAT,
        "status": "complete",
        "command": command,
        "quick": quick,
        "config": asdict(cfg),
        "guide_training": guide_recipe(cfg)[1].to_dict(),
        "workers": workers,
        "versions": library_versions(),
        "timings_s": timings,
        "judge_cohort": {"n_trials": cfg.judge_trials, "seed": cfg.seed + JUDGE_COHORT_SEED},
        "judge_competence_on_demo_trials": judge_competence,
        "transferred_trials": sorted(
            {r["novice"] for r in results.rows} | {r["expert"] for r in results.rows}
        ),
        "summary": results.summary,
        "tracking": tracking,
    }
    report = build_demo_report(
        out / "report.html",
        trajs=trajs,
        guide_report=guide_report,
        experiments=results,
        tracking=tracking,
        record=record,
    )
    seconds = time.perf_counter() - t0
    record["seconds"] = round(seconds, 1)
    atomic_write_json(out / "demo.json", record)
    files = {t.trial_id: t.meta.get("path") for t in trajs}
    first = results.rows[0] if results.rows else {}
    novice_path, expert_path = files.get(first.get("novice")), files.get(first.get("expert"))
    video = out / "video" / "eye.mp4"
    truth = out / "video" / "eye.truth.csv"
    return DemoResult(
        out_dir=out,
        report=report,
        summary=results.summary,
        seconds=seconds,
        novice_path=Path(novice_path) if novice_path else None,
        expert_path=Path(expert_path) if expert_path else None,
        video=video if video.is_file() else None,
        video_boxes=start_boxes(truth) if video.is_file() and truth.is_file() else None,
        video_suggestable=bool(
            trajs and cfg.video_seconds * trajs[0].rate >= guide_recipe(cfg)[0].window
        ),
    )


def start_boxes(truth_csv: str | Path) -> tuple[str, str]:
    """The pupil and tool boxes of a video's frame 0 as ``surgpath track`` takes them.

    Parameters
    ----------
    truth_csv : str or Path
        A ground-truth CSV (:func:`surgpath.tracking.evaluate.read_truth`).

    Returns
    -------
    (str, str)
        ``"X,Y,W,H"`` of the pupil and of the tool, rounded to whole pixels (what a user
        draws).

    Examples
    --------
    >>> import tempfile
    >>> f = Path(tempfile.mkdtemp()) / "v.truth.csv"
    >>> head = "frame,pupil_x,pupil_y,pupil_w,pupil_h,tool_x,tool_y,tool_w,tool_h,tip_x,tip_y"
    >>> row = "0,229.6,168.4,249.1,249.1,325.7,275.9,40,40,345,295"
    >>> _ = f.write_text(chr(10).join([head, row, "1" + row[1:]]))
    >>> start_boxes(f)
    ('230,168,249,249', '326,276,40,40')
    """
    from surgpath.tracking.evaluate import read_truth

    t = read_truth(truth_csv)
    return tuple(",".join(str(round(float(v))) for v in box[0]) for box in (t.pupil, t.tool))


def _tracking_stage(folder: Path, cfg: DemoConfig, progress: ProgressCallback | None) -> dict:
    """Render a synthetic video and score the default tracker on it."""
    from surgpath.tracking.evaluate import evaluate_video
    from surgpath.tracking.render import render_video
    from surgpath.tracking.targets import DEFAULT_REFLECTIONS
    from surgpath.tracking.trackers import DEFAULT_PUPIL_TRACKER, DEFAULT_TOOL_TRACKER

    rendered = render_video(folder / "eye.mp4", seconds=cfg.video_seconds, seed=cfg.seed)
    # the defaults only (chosen by `surgpath track-eval` over several videos; see RESULTS.md)
    return evaluate_video(
        rendered.video_path,
        rendered.truth_path,
        candidates={"pupil": [DEFAULT_PUPIL_TRACKER], "tool": [DEFAULT_TOOL_TRACKER]},
        reflections=sorted(set(DEFAULT_REFLECTIONS.values())),
        progress=progress,
    )
