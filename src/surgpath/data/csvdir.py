"""The project's own CSV format: one trajectory CSV, or a dataset folder.

A dataset folder has ``manifest.csv`` (``trial_id,path,label,score,subject,task``) and is read
with :func:`surgpath.trajectory.read_dataset`; synthetic data is written this way. A folder
of trajectory CSVs *without* a manifest is read too: every ``*.csv`` (with its sidecar),
sorted by name, the trial id defaulting to the file stem; ``manifest.csv``,
``skill_scores.csv`` and a video's ``*.truth.csv`` boxes are not trajectories.
"""

from __future__ import annotations

from pathlib import Path

from surgpath.errors import SurgpathInputError
from surgpath.progress import ProgressCallback, report
from surgpath.trajectory import Trajectory, empty_reason, read_dataset, read_trajectory

# CSVs that are not trajectories and may sit in a folder of them (a rendered video's
# ground-truth boxes, ``<video>.truth.csv``, beside the trajectory tracked from it)
_NOT_TRAJECTORIES = {"manifest.csv", "skill_scores.csv"}
_NOT_TRAJECTORY_SUFFIX = ".truth.csv"


def load_csv(
    source: str | Path,
    allow_nan: bool = False,
    progress: ProgressCallback | None = None,
    problems: list[str] | None = None,
) -> list[Trajectory]:
    """Load a trajectory CSV, a dataset folder with ``manifest.csv``, or a folder of CSVs.

    Parameters
    ----------
    source : str or Path
        A ``.csv`` file or a folder.
    allow_nan : bool
        Accept empty cells / NaN as gaps (e.g. lost tracking frames).
    progress : callable, optional
        ``progress(done, total, message)`` per file (folders without a manifest).
    problems : list of str, optional
        When given, a folder's trial files that are missing, empty or header-only are
        skipped and named here, and so are trials without a label (loaded), as the other
        formats' loaders do; without it they are errors. A malformed file is an error
        either way.

    Returns
    -------
    list of Trajectory
        ``meta['source']`` is set to ``csv`` where the file did not name a source.

    Raises
    ------
    SurgpathInputError
        A missing path, a folder with no CSVs, or any bad file (see
        :func:`surgpath.trajectory.read_trajectory`).
    """
    source = Path(source)
    if source.is_file():
        trajs = [read_trajectory(source, allow_nan=allow_nan)]
    elif source.is_dir():
        if (source / "manifest.csv").is_file():
            trajs = read_dataset(source, allow_nan=allow_nan, problems=problems)
        else:
            files = sorted(
                p
                for p in source.glob("*.csv")
                if p.name.lower() not in _NOT_TRAJECTORIES
                and not p.name.lower().endswith(_NOT_TRAJECTORY_SUFFIX)
            )
            if not files:
                raise SurgpathInputError(
                    "folder has neither manifest.csv nor trajectory CSVs", path=source
                )
            trajs = []
            for k, p in enumerate(files):
                reason = None if problems is None else empty_reason(p)
                if reason is not None:
                    problems.append(f"{p.name}: {reason} (skipped)")
                    continue
                t = read_trajectory(p, allow_nan=allow_nan)
                if not t.trial_id:
                    t = t.with_meta(trial_id=p.stem)
                trajs.append(t)
                report(progress, k + 1, len(files), p.name)
            if problems is not None:
                problems.extend(f"{t.trial_id}: no label" for t in trajs if t.label is None)
    else:
        raise SurgpathInputError("no such file or folder", path=source)
    return [t if t.meta.get("source") else t.with_meta(source="csv") for t in trajs]
