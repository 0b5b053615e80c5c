"""Skill from the window: load a model, assess the tracked and suggested paths, load or
construct a suggested path.

Skill levels are :meth:`surgpath.skill.skillmodel.SkillModel.assess`; suggested paths come
from ``surgpath suggest`` files or :func:`surgpath.transfer.suggest.suggest`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from PySide6 import QtWidgets

from surgpath.errors import SurgpathInputError
from surgpath.gui.workers import Job, JobCancelled
from surgpath.trajectory import Trajectory


class SkillActionsMixin:
    """Skill model, assessment and suggested paths (a mixin of the main window)."""

    def _choose_model(self) -> None:
        path = QtWidgets.QFileDialog.getExistingDirectory(
            self, "Skill model folder", str(self._last_dir())
        )
        if path:
            self.load_model(path)

    def load_model(self, folder: str | os.PathLike[str]) -> bool:
        """Load a skill model folder and assess the tracked path with it.

        The assessment runs in a worker, at once or when the running job has finished;
        without a tracked path the model is only loaded.

        Parameters
        ----------
        folder : str or PathLike
            The model folder (from ``surgpath train``).

        Returns
        -------
        bool
            True when the model was loaded; False when it could not be read, or reads
            channels a tracked path does not have (a model of JIGSAWS kinematics, say: its
            ``left_x``, ...); a message says why, and the previous model stays.
        """
        from surgpath.skill.store import load_model
        from surgpath.tracking.kinematics import KINEMATIC_CHANNELS

        try:
            model = load_model(folder)
            missing = [c for c in model.channels if c not in KINEMATIC_CHANNELS]
            if missing:  # it could never assess a path tracked here
                raise SurgpathInputError(
                    f"not a model of tracked video paths: it reads {', '.join(missing)}, "
                    f"which a tracked path does not have (its channels: "
                    f"{', '.join(KINEMATIC_CHANNELS[:7])}, ...: `surgpath track --help`)",
                    path=folder,
                )
        except SurgpathInputError as err:
            self._message("Cannot load the model", str(err))
            return False
        self.model = model
        self.model_path = Path(folder)
        self.skill_panel.set_model_name(self.model_path.name)
        # the previous model's verdicts are not this one's: cleared before it assesses
        # (or fails to: a path shorter than its window)
        self.assessment = self.suggested_assessment = None
        self._show_assessment()
        if self.trajectory is not None:
            self._assess_when_idle()
        return True

    def _assess_when_idle(self) -> None:
        """Assess now, or once the running job has finished (its result may be what is to
        be assessed: a suggested path computed in a worker)."""
        if self.runner.busy:
            self._assess_pending = True
        else:
            self.assess()

    def assess(self) -> bool:
        """Assess the tracked path (and the suggested path) with the model, in a worker.

        The panel and the timeline show the result when the worker is done; a suggested
        path that cannot be assessed (e.g. too short) is reported and the trainee's level
        stands.

        Returns
        -------
        bool
            True when the assessment was started; False without a model or a tracked path
            (a message says so) or while another job runs.
        """
        if self.model is None:
            self._message("No model", "Choose a skill model folder first (Skill > Choose model).")
            return False
        if self.trajectory is None:
            self._message("Nothing to assess", "Track the pupil and the tool first.")
            return False
        if self.runner.busy:
            return False
        model = self.model
        traj = self._assessable(self.trajectory)
        sug = self._assessable(self.suggested) if self.suggested is not None else None

        def work(progress: Any, cancel: Any) -> Any:
            progress(0, 2, "assessing")
            a = model.assess(traj)
            progress(1, 2, "assessing the suggested path")
            b, why = None, None
            if sug is not None:
                try:
                    b = model.assess(sug)
                except SurgpathInputError as err:  # e.g. too short: the trainee's level stands
                    why = str(err)
            progress(2, 2, "done")
            return a, b, why

        return self.runner.start(
            Job("assessment", work),
            on_success=self._assessed,
            on_failure=lambda msg: self._message("Cannot assess", msg),
        )

    def _assessable(self, traj: Trajectory) -> Trajectory:
        """The tracked path as ``surgpath assess`` reads the exported CSV: mm, relative, its
        gaps (NaN rows) kept; :func:`surgpath.skill.assess.assess_trajectory` cuts windows
        only between them, as for the CLI."""
        from surgpath.tracking.kinematics import session_to_trajectory

        if traj is self.trajectory and (traj.units != "mm" or not self.plot_options.relative):
            traj = session_to_trajectory(
                self.session, pupil_diameter_mm=self.plot_options.pupil_diameter_mm
            )
        return traj

    def _assessed(self, result: tuple[dict[str, Any], dict[str, Any] | None, str | None]) -> None:
        self.assessment, self.suggested_assessment, why = result
        self._show_assessment()
        if why is not None:
            self._message("Cannot assess the suggested path", why)

    def _show_assessment(self) -> None:
        a, b = self.assessment, self.suggested_assessment
        if a is None:
            self.skill_panel.set_assessment(None)
            self.timeline.set_skill_windows([])
            return
        wins = [(w["start_s"], w["end_s"], w["expert_probability"]) for w in a["windows"]]
        swins = (
            []
            if b is None
            else [(w["start_s"], w["end_s"], w["expert_probability"]) for w in b["windows"]]
        )
        # the windows' level, also for a model with a completion-time head: the video may
        # not hold the whole trial, and a suggested path keeps the trainee's clock anyway
        self.skill_panel.set_assessment(
            a["window_skill_level"], wins, None if b is None else b["window_skill_level"], swins
        )
        self.timeline.set_skill_windows(
            [(self.frame_at(s), self.frame_at(e), p) for s, e, p in wins]
        )

    def _choose_expert(self) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(
            self,
            "Expert path (CSV), or the reference.json of a saved expert reference",
            str(self._last_dir()),
            "Expert path or reference (*.csv reference.json);;Trajectory CSV (*.csv);;"
            "Expert reference (reference.json)",
        )
        if path:
            self.expert_path = Path(path)
            name = self.expert_path.name
            if name == "reference.json":
                name = f"reference {self.expert_path.parent.name}"
            self.skill_panel.set_expert_name(name)

    def _choose_suggested(self) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(
            self,
            "Suggested path (from surgpath suggest)",
            str(self._last_dir()),
            "Trajectory CSV (*.csv)",
        )
        if path:
            self.load_suggested(path)

    def load_suggested(self, path: str | os.PathLike[str]) -> bool:
        """Show a suggested path CSV (``surgpath suggest --out``) on the video and in the plots.

        Refused (with a message) with no video open, and for a path that does not belong to
        the open video: no ``x, y`` channels, another sampling rate, frames and times
        outside the video's, or, once a path is tracked, a sample that is not one of the
        tracked path's (:func:`~surgpath.tracking.kinematics.check_fits_video`: a suggestion
        keeps the sample times of the path it was made from).

        Parameters
        ----------
        path : str or PathLike
            The suggested path CSV; gaps (empty cells) are allowed.

        Returns
        -------
        bool
            True when the path is shown; False when it was refused.
        """
        from surgpath.tracking.kinematics import check_fits_video
        from surgpath.trajectory import read_trajectory

        if self.session is None:
            self._message(
                "Cannot load the suggested path",
                f"{path}: open the video first (a suggested path is shown on the video it "
                "was made for)",
            )
            return False
        if self.runner.busy:  # a suggestion in the making would replace it
            self._message("Busy", "Wait for the running job to finish (or cancel it) first.")
            return False
        try:
            sug = read_trajectory(path, allow_nan=True)
            check_fits_video(sug, self.fps, self.frame_count, path, tracked=self.trajectory)
        except SurgpathInputError as err:
            self._message("Cannot load the suggested path", str(err))
            return False
        self.set_suggested(sug)
        self.skill_panel.set_summary(f"suggested path: {Path(path).name} ({sug.n_samples} samples)")
        return True

    def set_suggested(self, traj: Trajectory | None) -> None:
        """Show (or, with None, hide) a suggested path; assessed once the runner is free.

        The previous suggestion's level and windows are cleared at once; the new path is
        assessed only when a model is loaded and a path is tracked.

        Parameters
        ----------
        traj : Trajectory or None
            The suggested path, in the trainee's frames and times; None hides it.
        """
        self.suggested = traj
        self.suggested_assessment = None
        self._show_assessment()
        self.refresh_session_views()
        if self.model is not None and self.trajectory is not None and traj is not None:
            self._assess_when_idle()

    def compute_suggested(self, ratio: float) -> bool:
        """Construct a suggested path in the app (``surgpath.transfer``), ``b/a = ratio``.

        The construction runs in a worker, from the tracked path (in mm, relative to the
        pupil) towards the chosen expert path or saved reference; Esc cancels it and
        nothing changes. When it is done the path is shown and assessed.

        Parameters
        ----------
        ratio : float
            The weight of the skill loss over the decision loss, ``b/a``.

        Returns
        -------
        bool
            True when the construction was started; False without a model, an expert or a
            tracked path, when the expert cannot be loaded (a message says why), or while
            another job runs.
        """
        if self.model is None or self.expert_path is None:
            self._message(
                "Suggested path",
                "Choose a skill model folder and an expert path first "
                "(Skill panel), or load a path made by `surgpath suggest`.",
            )
            return False
        if self.trajectory is None:
            self._message("Suggested path", "Track the pupil and the tool first.")
            return False
        if self.runner.busy:
            return False
        try:
            expert = load_teacher(self.expert_path)
            suggest = _suggest_function()
        except SurgpathInputError as err:
            self._message("Suggested path", str(err))
            return False
        novice = self._assessable(self.trajectory)
        lost = _lost_frames(novice)
        if lost.size:
            self._message(
                "Suggested path",
                f"The tracked path has {lost.size} lost frame{'s' if lost.size != 1 else ''} "
                f"(the first is frame {int(lost[0])}), and a suggestion needs every sample. "
                "Fill them with Edit > Interpolate gaps (I), or draw a box there and re-track, "
                "then suggest again.",
            )
            return False
        model = self.model
        made_with = {  # named in the suggestion's provenance (its report's guide)
            "guide_model": str(Path(self.model_path).resolve()) if self.model_path else None,
            "expert_files": [str(Path(self.expert_path).resolve())],
        }

        def work(progress: Any, cancel: Any) -> Any:
            return suggest(
                model, novice, expert, ratio=float(ratio), progress=progress, cancel=cancel
            )

        started = self.runner.start(
            Job("suggestion", work),
            on_progress=self._suggestion_progress,
            on_success=lambda result: self._suggested_done(result, float(ratio), made_with),
            on_failure=lambda msg: self._message("Cannot construct a suggested path", msg),
            on_cancel=lambda: self.statusBar().showMessage(
                "suggested path: cancelled, nothing changed", 8000
            ),
        )
        if started:  # at once: the first optimiser step can take seconds
            self.progress.setRange(0, 0)  # busy until the first step says how many
            self.status_progress.setText("preparing")
            self.statusBar().showMessage(
                f"computing the suggested path (b/a = {float(ratio):g})… Esc cancels"
            )
        return started

    def _suggestion_progress(self, done: int, total: int, message: str) -> None:
        """The construction's steps in words (the library reports ``loss 0.4611``)."""
        self.progress.setRange(0, max(total, 1))
        self.progress.setValue(done)
        self.status_progress.setText(f"suggested path: step {done} of {total}")

    def _choose_suggestion_report(self) -> None:
        if not self._report_ready():
            return
        stem = self.video_path.stem if getattr(self, "video_path", None) else "suggestion"
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            self,
            "Save the suggestion's report (HTML)",
            str(self._last_dir() / f"{stem}.suggestion.html"),
            "HTML report (*.html)",
        )
        if path:
            self.save_suggestion_report(path)

    def save_suggestion_report(self, path: str | os.PathLike[str]) -> bool:
        """Rate the shown suggestion against the tracked path and write its HTML report.

        In a worker: the guide (the chosen model), the same-size random and matched low-pass
        controls and the indicators, as ``surgpath suggest --report`` (no judge here: the
        page says so). Needs a model, a tracked path and a suggested path with the tracked
        path's samples (same count, times within half a frame).

        Parameters
        ----------
        path : str or PathLike
            The report to write (``.html`` or ``.htm``).

        Returns
        -------
        bool
            True when the report's job was started (the status bar says when it is saved);
            False when something is missing or does not match (a message says what), or
            while another job runs.
        """
        if not self._report_ready():
            return False
        if not str(path).lower().endswith((".html", ".htm")):
            self._message("Suggestion report", f"{path}: the report is an .html file")
            return False
        if self.runner.busy:
            return False
        from surgpath.report.suggestion import write_suggestion_report

        model, novice, sug = self.model, self._assessable(self.trajectory), self.suggested
        if sug.n_samples != novice.n_samples or not np.allclose(
            sug.times, novice.times, rtol=0.0, atol=0.5 / self.fps
        ):
            self._message(
                "Cannot write the suggestion report",
                f"the suggested path has {sug.n_samples} samples ({_span(sug)}) and the "
                f"tracked path {novice.n_samples} ({_span(novice)}): the report compares "
                "them sample by sample. Compute the suggestion again for the path as tracked "
                "now (or export it and run `surgpath suggest` on that CSV).",
            )
            return False
        made = sug.meta.get("provenance")  # in the app, or read from `surgpath suggest --out`
        made = made if isinstance(made, dict) else {}
        current = str(Path(self.model_path).resolve()) if self.model_path else ""
        built = made.get("guide_model")
        if isinstance(built, str) and built and current and Path(built) != Path(current):
            self._message(
                "Cannot write the suggestion report",
                f"the suggested path was made with the guide {built}, and the model now "
                f"chosen is {current}: the report rates a suggestion by the guide that made "
                "it. Choose that model again (Skill > Choose model), or compute the "
                "suggestion again with this one.",
            )
            return False
        # the construction's own record (b/a, steps, the stop, the budget, plausibility), as
        # `surgpath suggest --report` passes it
        record = {
            **made,
            "source": "surgpath gui",
            "guide_model": built if isinstance(built, str) and built else current,
            "novice_file": str(getattr(self, "video_path", "")),
            "expert_files": made.get("expert_files")
            or ([str(self.expert_path)] if self.expert_path else []),
        }

        def work(progress: Any, cancel: Any) -> Any:
            try:
                return write_suggestion_report(path, model, novice, sug, record=record)
            except SurgpathInputError:
                raise
            except OSError as err:  # as Export says it: the file asked for, in one line
                raise SurgpathInputError(f"{path}: {err.strerror or err}") from None
            except Exception as err:  # anything else: one line, never a traceback
                raise SurgpathInputError(
                    f"{path}: the report could not be made for this suggested path "
                    f"({type(err).__name__}: {_first_line(err)})"
                ) from None

        return self.runner.start(
            Job("suggestion report", work),
            on_success=lambda out: self.statusBar().showMessage(f"report saved: {out}", 8000),
            on_failure=lambda msg: self._message("Cannot write the suggestion report", msg),
        )

    def _report_ready(self) -> bool:
        """Whether a suggestion report can be made now; else say what is missing."""
        if self.model is None or self.trajectory is None or self.suggested is None:
            self._message(
                "Suggestion report",
                "Choose a model, track the path and compute or load a suggested path first.",
            )
            return False
        return True

    def _suggested_done(
        self, result: Any, ratio: float | None = None, made_with: dict[str, Any] | None = None
    ) -> None:
        traj = getattr(result, "trajectory", result)
        if isinstance(result, tuple):
            traj = result[0]
        if not isinstance(traj, Trajectory):
            self._message("Suggested path", f"unexpected result {type(result).__name__}")
            return
        if made_with:
            made = traj.meta.get("provenance")
            traj = traj.with_meta(
                provenance={**(made if isinstance(made, dict) else {}), **made_with}
            )
        self.set_suggested(traj)
        if ratio is None:
            ratio = self.skill_panel.ratio.value()
        self.skill_panel.set_summary(f"computed with b/a = {ratio:g}")
        made = traj.meta.get("provenance")
        steps = made.get("steps_run") if isinstance(made, dict) else None
        how = f" in {steps} steps" if isinstance(steps, int) else ""
        self.statusBar().showMessage(
            f"suggested path computed{how} (b/a = {ratio:g}): dashed in the plots and on the video",
            10000,
        )


def _lost_frames(traj: Trajectory) -> np.ndarray:
    """The video frames of a tracked path's samples with a non-finite value (lost frames)."""
    bad = ~np.isfinite(traj.data).all(axis=1)
    return traj.frames[bad]


def _span(traj: Trajectory) -> str:
    """``frames a..b, t0..t1 s`` of a path, for messages."""
    if traj.n_samples == 0:
        return "no samples"
    f, t = traj.frames, traj.times
    return f"frames {int(f.min())}..{int(f.max())}, {float(t.min()):.2f}..{float(t.max()):.2f} s"


def _first_line(err: BaseException) -> str:
    """The first line of an exception's text (a message box shows one line)."""
    lines = str(err).strip().splitlines()
    return lines[0] if lines else type(err).__name__


def load_teacher(path: str | os.PathLike[str]) -> Any:
    """Load the expert side of an in-app suggestion: a trajectory CSV, or a saved reference.

    A saved expert reference (``surgpath reference``) is chosen by its folder or its
    ``reference.json``; anything else is read as an expert trajectory CSV.

    Parameters
    ----------
    path : str or PathLike
        An expert trajectory CSV, a saved reference's folder or its ``reference.json``.

    Returns
    -------
    Trajectory or ExpertReference
        What :func:`surgpath.transfer.suggest.suggest` takes as its experts.

    Raises
    ------
    SurgpathInputError
        When the file or folder cannot be read as either.
    """
    from surgpath.trajectory import read_trajectory
    from surgpath.transfer.reference import ExpertReference

    p = Path(path)
    if p.is_dir() or p.name == "reference.json":
        return ExpertReference.load(p if p.is_dir() else p.parent)
    return read_trajectory(p)


def _suggest_function() -> Any:
    """The in-app path construction: ``fn(model, novice, expert, ratio, progress, cancel)``.

    A thin adapter over :func:`surgpath.transfer.suggest.suggest` (the same function as
    ``surgpath suggest``) that returns the suggested path, with the construction's
    provenance in its ``meta["provenance"]`` as a path read from ``surgpath suggest --out``
    has it, and maps its cancellation to the worker's :class:`JobCancelled`.
    """
    try:
        from surgpath.transfer.suggest import ConstructionCancelled
        from surgpath.transfer.suggest import suggest as construct
    except ImportError as err:
        raise SurgpathInputError(
            f"in-app path construction is not available ({err}); load a path made by "
            "`surgpath suggest` instead"
        ) from None

    def suggest(
        model: Any, novice: Trajectory, expert: Trajectory, ratio: float, progress: Any, cancel: Any
    ) -> Trajectory:
        try:
            res = construct(
                model, novice, expert, ratio=float(ratio), progress=progress, cancel=cancel
            )
            return res.path.with_meta(provenance=res.provenance())
        except ConstructionCancelled:
            raise JobCancelled() from None

    return suggest
