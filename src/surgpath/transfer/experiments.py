"""The paper's experiments (Results and Discussion), measured honestly.

(a) a ``b / a`` sweep (1.5, 5, 100) on one novice path with one expert reference (Tables 1-2);
(b) a less and a more expert reference at ``b / a = 5`` (Table 3: the better teacher helps
more); (c) up to four trials of one expert surgeon, each transferred to the same novice
(the paper: 55 % more expert on average); (d) the same on JIGSAWS, by calling
:func:`run_experiments` on JIGSAWS trials. Every row carries the guide's, the judge's and the
random control's improvement, the indicators (skill level, predictability, tremor, noise)
and the intent deviation. Tables are written as CSV and Markdown, figures as PNG.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import (
    atomic_directory,
    atomic_write_json,
    atomic_write_text,
    check_folder_kind,
    check_replaceable_name,
    library_versions,
    read_marked_json,
    some_names,
)
from surgpath.progress import ProgressCallback, report
from surgpath.trajectory import Trajectory, write_trajectory
from surgpath.transfer.construct import ConstructionConfig
from surgpath.transfer.experiment_jobs import (
    CONTROL_SEED,
    ConstructionTask,
    construction_seed_gains,
    judge_ceiling,
    run_tasks,
)
from surgpath.transfer.guide import Guide, as_guide
from surgpath.transfer.honesty import lowpass_control
from surgpath.transfer.judge import JudgeModel, judges_dict

__all__ = [
    "EVALUATE_FORMAT",
    "ExperimentResults",
    "check_evaluate_folder",
    "construction_seed_gains",
    "judge_ceiling",
    "run_experiments",
]

# the ``format`` of an evaluate output folder's results.json
EVALUATE_FORMAT = "surgpath-evaluate"
# what such a folder holds: these files, and the run's own paths/ and figures/ folders
EVALUATE_FILES = ("results.json", "table.csv", "table.md")
EVALUATE_OPTIONAL = ("report.html",)
EVALUATE_FOLDERS = ("paths", "figures")
# the keys of a results.json written before it had a format
_LEGACY_RESULTS_KEYS = ("rows", "summary", "details", "config", "ratios")
# under table.md: the back-and-forth columns are not what ``surgpath metrics`` of a path says
BACK_AND_FORTH_NOTE = (
    "back_and_forth_* columns count the novice and the suggestion both at the novice's chord; "
    "`surgpath metrics` of a path CSV counts it at that path's own chord "
    "(results.json: back_and_forth_own_chord)."
)

# paper table rows: name -> (indicator, sign): improvement = sign * relative change
PAPER_ROWS = {
    "predictability": ("sample_entropy", -1.0),
    "back_and_forth": ("back_and_forth", -1.0),
    "tremor": ("tremor_power_ratio", -1.0),
    "noise": ("speed_energy", -1.0),
    "sparc": ("sparc", 1.0),
    "ldlj": ("ldlj", 1.0),
}

# per extra judge ``<name>``: ``<name>_<suffix>`` (the primary judge has the judge_* columns)
JUDGE_SUFFIXES = (
    "before",
    "after",
    "improvement_pct",
    "improvement_points",
    "control_improvement_pct",
    "lowpass_improvement_pct",
    "retiming_control_improvement_pct",
)

TABLE_COLUMNS = (
    "experiment",
    "novice",
    "expert",
    "ratio",
    "guide_before",
    "guide_after",
    "guide_improvement_pct",
    "lowpass_guide_improvement_pct",
    "judge_before",
    "judge_after",
    "judge_improvement_pct",
    "judge_improvement_points",
    "control_judge_improvement_pct",
    "lowpass_judge_improvement_pct",
    "retiming_control_judge_improvement_pct",
    "judge_ceiling_pct",
    "judge_seed_min_pct",
    "judge_seed_max_pct",
    "judge_seed_n",
    "lowpass_cutoff_hz",
    "lowpass_deviation_mean_fraction",
    "predictability_improvement_pct",
    "back_and_forth_reduction_pct",
    "back_and_forth_floor_pct",
    "back_and_forth_2x_reduction_pct",
    "back_and_forth_4x_reduction_pct",
    "tremor_reduction_pct",
    "noise_reduction_pct",
    "sparc_improvement_pct",
    "lowpass_sparc_improvement_pct",
    "sparc_voluntary_improvement_pct",
    "ldlj_improvement_pct",
    "voluntary_path_change_pct",
    "deviation_mean_mm",
    "deviation_max_mm",
    "deviation_mean_fraction",
    "deviation_route_mean_fraction",
    "deviation_route_max_fraction",
    "dtw",
    "speed_over_range_pct",
    "novice_speed_over_range_pct",
    "accel_over_range_pct",
    "novice_accel_over_range_pct",
    "outside_region_pct",
    "warp_max_shift_s",
    "steps",
    "evenness_weight",
    "reversal_weight",
    "seconds",
)


@dataclass
class ExperimentResults:
    """What :func:`run_experiments` produced.

    Attributes
    ----------
    rows : list of dict
        One per construction (keys :data:`TABLE_COLUMNS`).
    tables : dict of str to Path
        ``csv`` and ``md`` paths of the table.
    figures : dict of str to Path
        PNG per figure name (``ratio_1.5``, ``teachers``, ...).
    summary : dict
        Headline numbers (means per experiment).
    out_dir : Path
    details : list of dict
        The full evaluation of every construction.
    config : dict
        The construction settings shared by the runs (:meth:`ConstructionConfig.to_dict`).
    choice : dict of str to str
        Which trials were taken and why (:func:`choice_reason`): ``novice``, ``expert``
        and ``weaker`` (the less expert of experiment b).
    """

    rows: list[dict[str, Any]]
    tables: dict[str, Path]
    figures: dict[str, Path]
    summary: dict[str, Any]
    out_dir: Path
    details: list[dict[str, Any]] = field(default_factory=list)
    config: dict[str, Any] = field(default_factory=dict)
    choice: dict[str, str] = field(default_factory=dict)


def check_evaluate_folder(path: str | Path) -> Path:
    """Refuse, before any work, an output folder that is not an earlier evaluate output.

    The counterpart of :func:`surgpath.io_utils.check_replaceable` (``reference``,
    ``train-judge``) for :func:`run_experiments`, whose folder also holds the folders
    ``paths/`` and ``figures/``: it may be new, empty, or one this function wrote
    (``results.json`` of format :data:`EVALUATE_FORMAT`, or one written before it had a
    format, with ``table.csv`` and ``table.md``; besides those only ``report.html``,
    ``paths/`` and ``figures/``, which are the run's own). Such a folder is replaced whole.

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
        ``path`` is a file, ``.``/``..``/the current folder, or a non-empty folder that is
        not an evaluate output (the message names what does not belong).

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> _ = (d / "notes.txt").write_text("x")
    >>> check_evaluate_folder(d)
    Traceback (most recent call last):
    ...
    surgpath.errors.SurgpathInputError: ...: exists and is not an evaluate output folder (...
    """
    dest = check_folder_kind(path, "evaluate output", _not_an_evaluate_folder)
    return check_replaceable_name(dest) if dest.exists() else dest


def _not_an_evaluate_folder(dest: Path, entries: list[str]) -> str:
    """Why ``dest`` is not an evaluate output folder (empty: it is one)."""
    marker = dest / "results.json"
    if not marker.is_file():
        return f"no results.json; it holds {some_names(entries)}"
    info, why = read_marked_json(marker, EVALUATE_FORMAT)
    legacy = (  # written before the format was recorded
        info is not None
        and info.get("format") is None
        and all(k in info for k in _LEGACY_RESULTS_KEYS)
    )
    if why and not legacy:
        return f"its results.json {why}"
    lacking = [n for n in EVALUATE_FILES if not (dest / n).is_file()]
    if lacking:
        return f"it lacks {', '.join(lacking)}"
    foreign = []
    for n in entries:
        q = dest / n
        if q.is_symlink():
            foreign.append(n)
        elif n in EVALUATE_FOLDERS:
            if not q.is_dir():
                foreign.append(n)
        elif n not in (*EVALUATE_FILES, *EVALUATE_OPTIONAL) or not q.is_file():
            foreign.append(n)
    if foreign:
        return f"it also holds {some_names(foreign)}, which such a folder does not"
    return ""


# experiments whose summary is kept per ratio (``a_ratio_5``, ``e_novices_100``, ...)
PER_RATIO = ("a_ratio", "e_novices")


def _number(t: Trajectory, key: str) -> float | None:
    """``t.meta[key]`` as a finite float, None when absent or not a finite number."""
    v = t.meta.get(key)
    try:
        f = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return f if np.isfinite(f) else None


def skill_rank(t: Trajectory) -> float:
    """The sort key of a trial by skill, least skilled first.

    ``meta["skill"]``, else ``meta["score"]``, else 0.5. A synthetic set's
    ``meta["skill"]`` is the surgeon's, the same for all of one surgeon's trials; such
    ties keep the data set's order (Python's sort and ``min`` are stable), so the first
    listed of the tied trials is taken (the demo's novice S04_T01, for instance).

    Parameters
    ----------
    t : Trajectory
        A labelled trial.

    Returns
    -------
    float
        The skill.

    Examples
    --------
    >>> import numpy as np
    >>> from surgpath.trajectory import Trajectory
    >>> a = Trajectory(np.zeros((4, 2)), ("x", "y"), 30.0, meta={"trial_id": "a", "skill": 0.1})
    >>> b = a.with_meta(trial_id="b")
    >>> c = a.with_meta(trial_id="c", skill=0.05)
    >>> [t.trial_id for t in sorted([a, b, c], key=skill_rank)]
    ['c', 'a', 'b']
    """
    for k in ("skill", "score"):
        v = _number(t, k)
        if v is not None:
            return v
    return 0.5


def choice_reason(trajs: Sequence[Trajectory], chosen: Trajectory, role: str) -> str:
    """Why :func:`choose_trials` took ``chosen``, in one line (for the terminal and reports).

    Parameters
    ----------
    trajs : sequence of Trajectory
        The candidates of that role (the novice trials, or the expert trials).
    chosen : Trajectory
        The trial taken.
    role : str
        ``"novice"`` (the least skilled) or ``"expert"`` (the most skilled).

    Returns
    -------
    str
        E.g. ``"S04_T01: the least skilled novice (skill 0.0709; tied with 4 other trials:
        the first listed in the data set)"``.
    """
    what = "least" if role == "novice" else "most"
    skill = skill_rank(chosen)
    which = "skill" if _number(chosen, "skill") is not None else "score"
    if _number(chosen, "skill") is None and _number(chosen, "score") is None:
        which = "no skill or score recorded"
    tied = [t for t in trajs if t is not chosen and skill_rank(t) == skill]
    head = f"{chosen.trial_id}: the {what} skilled {role}"
    if which.startswith("no "):
        base = f"{head} ({which}"
    else:
        base = f"{head} ({which} {skill:.4g}"
    if not tied:
        return base + ")"
    n = f"{len(tied)} other trial{'s' if len(tied) > 1 else ''}"
    return f"{base}; tied with {n}: the first listed in the data set)"


def choose_trials(
    trajs: Sequence[Trajectory],
) -> tuple[Trajectory, list[Trajectory], Trajectory, list[Trajectory]]:
    """The novice (least skilled), the experts by skill, the less expert, the best's trials.

    Parameters
    ----------
    trajs : sequence of Trajectory
        Labelled trials; skill is ``meta["skill"]``, else ``meta["score"]``, else 0.5, and
        ties (one surgeon's trials share a synthetic ``skill``) keep the data set's order:
        the first listed is taken (:func:`skill_rank`).

    Returns
    -------
    novice : Trajectory
    experts : list of Trajectory
        Best first.
    weaker : Trajectory
        The least skilled expert (for experiment b).
    same_surgeon : list of Trajectory
        Up to four trials of the best expert's surgeon (experiment c).

    Raises
    ------
    SurgpathInputError
        No novice or no expert trial.
    """
    novices = [t for t in trajs if t.label == "novice"]
    experts = [t for t in trajs if t.label == "expert"]
    if not novices or not experts:
        raise SurgpathInputError(
            "the experiments need at least one novice and one expert trial (labels)"
        )
    novice = min(novices, key=skill_rank)
    experts = sorted(experts, key=skill_rank, reverse=True)  # stable: ties keep their order
    best = experts[0]
    same = [t for t in experts if t.subject == best.subject][:4]
    return novice, experts, experts[-1], same


def other_novices(trajs: Sequence[Trajectory], novice: Trajectory, n: int) -> list[Trajectory]:
    """Up to ``n`` more novice trials for experiment (e), one per other novice surgeon.

    Each is the least skilled trial of its surgeon (:func:`skill_rank`; of tied trials the
    first listed); surgeons are taken least skilled first.
    A single novice trial is weak evidence (a suggestion can happen to suit it), so
    experiment (e) repeats the paper's ratios on these.

    Parameters
    ----------
    trajs : sequence of Trajectory
        Labelled trials.
    novice : Trajectory
        The novice of experiments (a)-(c), excluded with its surgeon.
    n : int
        How many at most.

    Returns
    -------
    list of Trajectory
    """
    best: dict[str, Trajectory] = {}
    for t in trajs:
        if t.label != "novice" or t.subject == novice.subject:
            continue
        if t.subject not in best or skill_rank(t) < skill_rank(best[t.subject]):
            best[t.subject] = t
    return sorted(best.values(), key=skill_rank)[: max(0, int(n))]


def _row(
    experiment: str, novice: Trajectory, expert: Trajectory, ratio: float, ev: dict, res
) -> dict[str, Any]:
    ch = ev["indicators"]["change_pct"]
    judge = ev.get("judge", {})
    ctrl = ev["control"].get("judge", {})
    row = {
        "experiment": experiment,
        "novice": novice.trial_id,
        "expert": expert.trial_id,
        "ratio": ratio,
        "guide_before": ev["guide"]["before"],
        "guide_after": ev["guide"]["after"],
        "guide_improvement_pct": ev["guide"]["improvement_pct"],
        "lowpass_guide_improvement_pct": ev.get("lowpass", {})
        .get("guide", {})
        .get("improvement_pct", float("nan")),
        "judge_before": judge.get("before", float("nan")),
        "judge_after": judge.get("after", float("nan")),
        "judge_improvement_pct": judge.get("improvement_pct", float("nan")),
        "judge_improvement_points": judge.get("improvement_points", float("nan")),
        "control_judge_improvement_pct": ctrl.get("improvement_pct", float("nan")),
        "lowpass_judge_improvement_pct": ev.get("lowpass", {})
        .get("judge", {})
        .get("improvement_pct", float("nan")),
        "retiming_control_judge_improvement_pct": ev.get("control_retiming", {})
        .get("judge", {})
        .get("improvement_pct", float("nan")),
        "lowpass_cutoff_hz": ev.get("lowpass", {}).get("cutoff_hz", float("nan")),
        "lowpass_deviation_mean_fraction": ev.get("lowpass", {})
        .get("deviation", {})
        .get("mean_pupil_fraction", float("nan")),
        "deviation_mean_mm": ev["deviation"]["mean_mm"],
        "deviation_max_mm": ev["deviation"]["max_mm"],
        "deviation_mean_fraction": ev["deviation"]["mean_pupil_fraction"],
        "deviation_route_mean_fraction": ev["deviation"].get("route_mean_fraction", float("nan")),
        "deviation_route_max_fraction": ev["deviation"].get("route_max_fraction", float("nan")),
        "dtw": ev["deviation"]["dtw"],
        # shares of samples outside the expert range (each arm its own for two instruments)
        "speed_over_range_pct": 100 * res.plausibility["after"]["share_speed_over"],
        "novice_speed_over_range_pct": 100 * res.plausibility["before"]["share_speed_over"],
        "accel_over_range_pct": 100 * res.plausibility["after"]["share_accel_over"],
        "novice_accel_over_range_pct": 100 * res.plausibility["before"]["share_accel_over"],
        "outside_region_pct": 100 * res.plausibility["after"]["share_outside_region"],
        "warp_max_shift_s": res.provenance()["warp_max_shift_samples"] / novice.rate,
        "steps": res.steps_run,
        "evenness_weight": res.config.evenness_weight,
        "reversal_weight": res.config.reversal_weight,
        "seconds": res.seconds,
    }
    names = {
        "predictability": "predictability_improvement_pct",
        "back_and_forth": "back_and_forth_reduction_pct",
        "tremor": "tremor_reduction_pct",
        "noise": "noise_reduction_pct",
        "sparc": "sparc_improvement_pct",
        "ldlj": "ldlj_improvement_pct",
    }
    for key, (ind, sign) in PAPER_ROWS.items():
        row[names[key]] = sign * ch.get(ind, float("nan"))
    # the back-and-forth reduction of attenuating everything above the intent band
    floor = ev.get("intent_floor", {}).get("change_pct", {})
    row["back_and_forth_floor_pct"] = -floor.get("back_and_forth", float("nan"))
    row["voluntary_path_change_pct"] = ev.get("economy", {}).get("change_pct", float("nan"))
    # SPARC of the matched low-pass (what removing the tremor alone does to whole-speed
    # SPARC) and of the voluntary speed (SPARC with the tremor left out)
    lp_ch = ev.get("lowpass", {}).get("indicator_change_pct", {})
    row["lowpass_sparc_improvement_pct"] = lp_ch.get("sparc", float("nan"))
    row["sparc_voluntary_improvement_pct"] = ev.get("voluntary_sparc", {}).get(
        "change_pct", float("nan")
    )
    scales = ev.get("reversal_scales", {})
    for m, red in zip(scales.get("multiples", []), scales.get("reduction_pct", []), strict=True):
        if m != 1:  # 1x is back_and_forth_reduction_pct (both at the novice's chord)
            row[f"back_and_forth_{m:g}x_reduction_pct"] = red
    for jname in judge_column_names(ev):
        jv = ev["judges"][jname]
        for suffix in JUDGE_SUFFIXES[:4]:
            row[f"{jname}_{suffix}"] = jv[suffix]
        row[f"{jname}_control_improvement_pct"] = jv["control"]["improvement_pct"]
        row[f"{jname}_lowpass_improvement_pct"] = jv.get("lowpass", {}).get(
            "improvement_pct", float("nan")
        )
        row[f"{jname}_retiming_control_improvement_pct"] = jv.get("retiming_control", {}).get(
            "improvement_pct", float("nan")
        )
    return row


def judge_column_names(ev: dict[str, Any]) -> list[str]:
    """Names of the judges that get their own column set (all but one named ``judge``).

    Parameters
    ----------
    ev : dict
        An evaluation (:func:`~surgpath.transfer.honesty.evaluate_suggestion`).

    Returns
    -------
    list of str
        In the order of ``ev["judges"]``; empty without judges.
    """
    return [n for n in ev.get("judges", {}) if n != "judge"]


def table_columns(rows: Sequence[dict[str, Any]]) -> list[str]:
    """:data:`TABLE_COLUMNS` plus the per-judge columns present in ``rows``.

    Parameters
    ----------
    rows : sequence of dict
        Table rows.

    Returns
    -------
    list of str
        :data:`TABLE_COLUMNS`, then every other key in the order first met.
    """
    cols = list(TABLE_COLUMNS)
    for r in rows:
        cols += [k for k in r if k not in cols]
    return cols


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        if not math.isfinite(v):  # results.json's null: an empty cell, not "nan"
            return ""
        if v == 0:
            return "0"  # not "-0"
        return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.3e}"
    return str(v)


def _csv_cell(v: Any) -> Any:
    """A table.csv cell: an undefined number (NaN, null in results.json) is left empty."""
    return "" if isinstance(v, float) and not math.isfinite(v) else v


def table_csv(rows: Sequence[dict[str, Any]]) -> str:
    """CSV text of the rows (columns :func:`table_columns`).

    Parameters
    ----------
    rows : sequence of dict
        Table rows; a missing cell is empty.

    Returns
    -------
    str
        A header line, then one line per row (newline line endings).
    """
    cols = table_columns(rows)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: _csv_cell(r.get(k, "")) for k in cols})
    return buf.getvalue()


def table_markdown(rows: Sequence[dict[str, Any]], columns: Sequence[str] | None = None) -> str:
    """A Markdown table of the rows (default columns :func:`table_columns`).

    Parameters
    ----------
    rows : sequence of dict
        Table rows; a missing cell is empty, floats have 4 significant digits.
    columns : sequence of str, optional
        The columns, in order.

    Returns
    -------
    str
        Ending in a newline.
    """
    columns = table_columns(rows) if columns is None else columns
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(c, "")) for c in columns) + " |")
    return "\n".join(lines) + "\n"


def plot_paths(
    novice: Trajectory,
    suggestion: Trajectory,
    title: str,
    path: Path,
    lowpass_hz: float | None = None,
    base_label: str = "novice",
) -> Path:
    """Base vs constructed path as a PNG: x-y plane, x(t), y(t), speed (whole and a few
    seconds around the largest change) and the distance from the base over time.

    A path of several arms (JIGSAWS' ``left_*`` and ``right_*``) is drawn for its first arm;
    the title and the axis labels name it, and the arms not drawn.

    Parameters
    ----------
    novice, suggestion : Trajectory
        The base path and the suggestion made from it.
    title : str
        The figure's title.
    path : Path
        Where the PNG goes (written whole, then renamed).
    lowpass_hz : float, optional
        The matched low-pass control's cut-off in Hz (an evaluation's
        ``["lowpass"]["cutoff_hz"]``, :func:`surgpath.transfer.honesty.matched_lowpass`):
        the novice filtered so (:func:`~surgpath.transfer.honesty.lowpass_control`) is
        drawn dashed beside them, so a reader sees what the suggestion does beyond a filter.
        None or ``inf`` (no filtering matched): not drawn.
    base_label : str
        What the legend calls the base path (``"your path"`` on a trainee's page).

    Returns
    -------
    Path
        ``path``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    chans = [c for c in suggestion.channels if c in novice.channels][:3]
    groups = novice.position_groups()
    arm = ""  # a path of several arms (JIGSAWS) is drawn for its first arm, said so
    if len(groups) > 1:
        arm, first = next(iter(groups.items()))
        chans = list(first)
        others = [k for k in groups if k != arm]
        title = f"{title} ({arm} arm shown; {', '.join(others)} not drawn)"
    who = f"{arm} " if arm else ""
    pos_n = novice.select(chans).data
    pos_p = suggestion.select(chans).data
    drawn = lowpass_hz is not None and np.isfinite(lowpass_hz)
    pos_l = lowpass_control(novice, chans, float(lowpass_hz)).select(chans).data if drawn else None
    t = novice.times
    lp_style = {"lw": 0.8, "ls": "--", "color": "0.45"}
    lines = [(base_label, pos_n, {"lw": 0.8}), ("suggested", pos_p, {"lw": 0.8})]
    if pos_l is not None:
        lp_label = f"{base_label} low-passed at {lowpass_hz:.3g} Hz (same tremor)"
        lines.append((lp_label, pos_l, lp_style))
    speeds = [np.linalg.norm(np.gradient(d, t, axis=0), axis=1) for _, d, _ in lines]
    fig, ax = plt.subplots(2, 3, figsize=(14, 7))
    for label, d, style in lines:
        ax[0, 0].plot(d[:, 0], d[:, 1], **style, label=label)
    ax[0, 0].set_aspect("equal", adjustable="datalim")
    ax[0, 0].set_xlabel(f"{chans[0]} ({novice.units})")
    ax[0, 0].set_ylabel(f"{chans[1]} ({novice.units})")
    ax[0, 0].legend(fontsize=8)
    for k, a in ((0, ax[0, 1]), (1, ax[0, 2])):
        for _, d, style in lines:
            a.plot(t, d[:, k], **style)
        a.set_xlabel("time (s)")
        a.set_ylabel(f"{chans[k]} ({novice.units})")
    for (_, _, style), sp in zip(lines, speeds, strict=True):
        ax[1, 0].plot(t, sp, **style)
    ax[1, 0].set_xlabel("time (s)")
    ax[1, 0].set_ylabel(f"{who}speed ({novice.units}/s)")
    # a few seconds around the largest change, where the curves can be told apart
    dev = np.linalg.norm(pos_p - pos_n, axis=1)
    centre = float(t[int(np.argmax(dev))]) if dev.size else 0.0
    half = min(2.5, 0.5 * float(t[-1] - t[0])) if t.size > 1 else 0.0
    near = (t >= centre - half) & (t <= centre + half)
    for (_, _, style), sp in zip(lines, speeds, strict=True):
        ax[1, 1].plot(t[near], sp[near], **style)
    ax[1, 1].set_xlabel("time (s)")
    ax[1, 1].set_ylabel(f"{who}speed ({novice.units}/s)")
    ax[1, 1].set_title("around the largest change", fontsize=9)
    ax[1, 2].plot(t, dev, lw=0.8, color="C1", label="suggested")
    if pos_l is not None:
        ax[1, 2].plot(t, np.linalg.norm(pos_l - pos_n, axis=1), **lp_style, label="low-passed")
    ax[1, 2].set_xlabel("time (s)")
    ax[1, 2].set_ylabel(f"{who}distance from the base path ({novice.units})")
    ax[1, 2].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
    return path


def _job_key(novice: Trajectory, expert: Trajectory, ratio: float) -> str:
    return f"{novice.trial_id}<{expert.trial_id}@{ratio:g}"


def _is_folder(x: Any) -> bool:
    return isinstance(x, str | Path)


def _model_folders(guide: Any, judge: Any) -> tuple[Path, dict[str, Path]] | None:
    """``(guide folder, {judge name: folder})`` when every model is given as a folder."""
    if not _is_folder(guide):
        return None
    if judge is None:
        return Path(guide), {}
    if _is_folder(judge):
        return Path(guide), {"judge": Path(judge)}
    if isinstance(judge, dict) and all(_is_folder(v) for v in judge.values()):
        return Path(guide), {str(k): Path(v) for k, v in judge.items()}
    return None


def _loaded_guide(guide: Any) -> Any:
    if _is_folder(guide):
        from surgpath.skill.store import load_model

        return load_model(guide)
    return guide


def _loaded_judges(judge: Any) -> Any:
    from surgpath.transfer.judge import load_judge

    if _is_folder(judge):
        return load_judge(judge, name="judge")
    if isinstance(judge, dict):  # a folder's judge is named by its key (so in the workers)
        return {k: load_judge(v, name=k) if _is_folder(v) else v for k, v in judge.items()}
    return judge


def run_experiments(
    guide: Guide | Any,
    judge: Any | None,
    trajs: Sequence[Trajectory],
    out_dir: str | Path,
    ratios: Sequence[float] = (1.5, 5, 100),
    progress: ProgressCallback | None = None,
    config: ConstructionConfig | None = None,
    n_controls: int = 5,
    figures: bool = True,
    name: str = "",
    extra_novices: int = 0,
    extra_ratios: Sequence[float] = (5, 100),
    ceiling_ratios: Sequence[float] = (5, 100),
    seed_repeats: int = 0,
    repeat_ratios: Sequence[float] = (5, 100),
    workers: int = 1,
    finish: Callable[[ExperimentResults], Any] | None = None,
) -> ExperimentResults:
    """Run experiments (a)-(c) (and (e)) on ``trajs`` and write tables and figures into ``out_dir``.

    Parameters
    ----------
    guide : Guide, SkillModel, str or Path
        Used in the optimisation (a model folder is loaded).
    judge : judge, sequence or mapping of judges, optional
        Independent judges (:class:`~surgpath.transfer.judge.JudgeModel` or ``SkillModel``,
        trained without the transferred trials; see :func:`judge_overlap`), or a mapping of
        names to judge folders. The first is the primary judge (the ``judge_*`` columns);
        every other one named ``<name>`` gets the ``<name>_*`` columns
        (:data:`JUDGE_SUFFIXES`), e.g. ``judge_velocity_improvement_pct``.
    trajs : sequence of Trajectory
        Labelled trials (``novice``/``expert``); experiment (d) is this call on JIGSAWS.
    out_dir : str or Path
        Receives ``table.csv``, ``table.md``, ``results.json``, ``figures/*.png`` and the
        suggested paths ``paths/*.csv``. It must be new, empty or an earlier output of this
        function (:func:`check_evaluate_folder`, checked before any construction), and is
        built in a temporary sibling that replaces it whole once complete, so a folder
        never mixes two runs (``figures`` and ``paths`` are the run's own).
    ratios : sequence of float
        ``b / a`` values of experiment (a).
    progress : callable, optional
    config : ConstructionConfig, optional
        Everything but the ratio (default settings otherwise).
    n_controls : int
        Random controls per construction.
    figures : bool
        Draw the PNG figures.
    name : str
        Prefix of the figure titles (e.g. ``"synthetic"``, ``"JIGSAWS"``).
    extra_novices : int
        Experiment (e): this many other novices (:func:`other_novices`), each transferred
        from the best expert at every ratio of ``extra_ratios``; the summary keys are
        ``e_novices_<ratio>`` (means over these novices and the first one).
    extra_ratios : sequence of float
        Ratios of experiment (e).
    ceiling_ratios : sequence of float
        Ratios of experiment (a) at which the primary judge, when it reads positions, is
        also used as its own guide (:func:`judge_ceiling`): the row's ``judge_ceiling_pct``
        (NaN elsewhere). Empty: none.
    seed_repeats : int
        At the ratios of experiment (a) in ``repeat_ratios``, this many more constructions
        with the construction seeds ``seed + 1 ...`` (window offsets; everything else the same),
        scored by the primary judge: the row's ``judge_seed_min_pct`` /
        ``judge_seed_max_pct`` over all ``judge_seed_n`` seeds, the first one included (a
        suggestion is one point of a flat valley of the loss, so one run is one draw).
    repeat_ratios : sequence of float
        Where ``seed_repeats`` apply.
    workers : int
        Processes the constructions run in (:mod:`surgpath.transfer.experiment_jobs`; the
        rows do not depend on it). Above 1 the guide and the judges must be given as model
        folders (each worker loads them), and the caller's script needs an
        ``if __name__ == "__main__":`` guard, as for any spawned process.
    finish : callable, optional
        ``finish(staged)``, called with the results as they stand in the temporary folder
        (``staged.out_dir``, tables and figures there) before it replaces ``out_dir``: what
        it writes into ``staged.out_dir`` (``surgpath evaluate``'s ``report.html``) is part
        of the output, and when it raises, ``out_dir`` is left as it was.

    Returns
    -------
    ExperimentResults

    Raises
    ------
    ValueError
        ``workers > 1`` with models given as objects rather than folders.
    SurgpathInputError
        ``out_dir`` is not an evaluate output folder (:func:`check_evaluate_folder`).
    """
    out = check_evaluate_folder(out_dir)
    model_dirs = _model_folders(guide, judge)
    if workers > 1 and model_dirs is None:
        raise ValueError("workers > 1 needs the guide and the judges as model folders")
    g = as_guide(_loaded_guide(guide))
    j = judges_dict(_loaded_judges(judge))
    base = config or ConstructionConfig()
    novice, experts, weaker, same = choose_trials(trajs)
    best = experts[0]
    novices = [t for t in trajs if t.label == "novice"]
    choice = {
        "novice": choice_reason(novices, novice, "novice"),
        "expert": choice_reason(experts, best, "expert"),
        "weaker": f"{weaker.trial_id}: the least skilled expert (same rule, reversed)",
    }
    jobs: list[tuple[str, Trajectory, float, Trajectory]] = [
        ("a_ratio", best, float(r), novice) for r in ratios
    ]
    if weaker.trial_id != best.trial_id:
        jobs.append(("b_teacher", weaker, 5.0, novice))
    jobs += [("c_same_surgeon", e, 5.0, novice) for e in same]
    extra = other_novices(trajs, novice, extra_novices)
    if extra:
        for nov in (novice, *extra):
            jobs += [("e_novices", best, float(r), nov) for r in extra_ratios]
    first = next(iter(j.values()), None)
    tasks: dict[str, ConstructionTask] = {}
    for exp, expert, ratio, nov in jobs:
        key = _job_key(nov, expert, ratio)
        if key in tasks:  # the same construction already asked for (a at 5 == c's first)
            continue
        a_row = exp == "a_ratio" and first is not None
        tasks[key] = ConstructionTask(
            key,
            nov,
            expert,
            ratio,
            ceiling=a_row and ratio in ceiling_ratios,
            seed_repeats=int(seed_repeats) if a_row and ratio in repeat_ratios else 0,
        )
    done = run_tasks(
        list(tasks.values()),
        base,
        n_controls,
        guide=g,
        judges=j,
        workers=workers,
        model_dirs=model_dirs,
        progress=progress,
    )
    rows, details, figs = [], [], {}
    written: set[str] = set()
    # the whole folder is built beside the old one and replaces it once complete, so an
    # output folder never mixes two runs (a figure of a ratio not asked for this time)
    with atomic_directory(out) as tmp:
        paths_dir = tmp / "paths"
        paths_dir.mkdir()
        figs_dir = tmp / "figures"
        if figures:
            figs_dir.mkdir()
        for exp, expert, ratio, nov in jobs:
            key = _job_key(nov, expert, ratio)
            outcome = done[key]
            res, ev = outcome.result, outcome.evaluation
            if key not in written:
                written.add(key)
                stem = f"{nov.trial_id}_from_{expert.trial_id}_ratio{ratio:g}".replace("/", "_")
                write_trajectory(res.path, paths_dir / f"{stem}.csv", provenance=res.provenance())
                if figures and exp == "a_ratio":
                    plot_paths(
                        nov,
                        res.path,
                        f"{name} b/a = {ratio:g}: {nov.trial_id} with {expert.trial_id}".strip(),
                        figs_dir / f"{stem}.png",
                        lowpass_hz=ev.get("lowpass", {}).get("cutoff_hz"),
                    )
                    figs[f"ratio_{ratio:g}"] = out / "figures" / f"{stem}.png"
            row = _row(exp, nov, expert, ratio, ev, res)
            is_a = exp == "a_ratio"
            ceiling = outcome.ceiling_pct if is_a and tasks[key].ceiling else None
            row["judge_ceiling_pct"] = float("nan") if ceiling is None else ceiling
            row.update(
                judge_seed_n=1, judge_seed_min_pct=float("nan"), judge_seed_max_pct=float("nan")
            )
            seeds = {
                "construction_seed": base.seed,
                "control_seeds": [CONTROL_SEED + i for i in range(n_controls)],
            }
            if is_a and tasks[key].seed_repeats > 0:
                gains = [row["judge_improvement_pct"], *outcome.seed_gains]
                row.update(
                    judge_seed_n=len(gains),
                    judge_seed_min_pct=float(np.nanmin(gains)),
                    judge_seed_max_pct=float(np.nanmax(gains)),
                )
                # each seed's gain by value, the row's own first
                seeds["judge_gain_pct_by_construction_seed"] = {
                    str(base.seed + k): g for k, g in enumerate(gains)
                }
            rows.append(row)
            details.append(
                {
                    "experiment": exp,
                    "novice": nov.trial_id,
                    "expert": expert.trial_id,
                    "ratio": ratio,
                    "seeds": seeds,
                    **ev,
                }
            )
        report(progress, len(jobs), len(jobs), "tables")
        summary = summarise(rows)
        involved = [novice, *extra, *experts]
        summary["judge_saw_transferred_trials"] = judge_overlap(first, involved) if j else None
        summary["judges"] = {
            name: {
                **(jm.describe() if isinstance(jm, JudgeModel) else {"name": name}),
                "saw_transferred_trials": judge_overlap(jm, involved),
            }
            for name, jm in j.items()
        }
        atomic_write_text(tmp / "table.csv", table_csv(rows))
        atomic_write_text(
            tmp / "table.md", table_markdown(rows) + "\n" + BACK_AND_FORTH_NOTE + "\n"
        )
        atomic_write_json(
            tmp / "results.json",
            {
                "format": EVALUATE_FORMAT,
                "trial_choice": choice,
                "rows": rows,
                "summary": summary,
                "details": details,
                "config": base.to_dict(),
                "ratios": list(ratios),
                "versions": library_versions(),
            },
        )
        if finish is not None:
            finish(
                ExperimentResults(
                    rows=rows,
                    tables={"csv": tmp / "table.csv", "md": tmp / "table.md"},
                    figures={k: tmp / "figures" / Path(v).name for k, v in figs.items()},
                    summary=summary,
                    out_dir=tmp,
                    details=details,
                    config=base.to_dict(),
                    choice=choice,
                )
            )
    csv_path, md_path = out / "table.csv", out / "table.md"
    return ExperimentResults(
        rows=rows,
        tables={"csv": csv_path, "md": md_path},
        figures=figs,
        summary=summary,
        out_dir=out,
        details=details,
        config=base.to_dict(),
        choice=choice,
    )


def _nanmean(values: Sequence[Any]) -> float:
    v = np.asarray([x if isinstance(x, int | float) else np.nan for x in values], dtype=float)
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else float("nan")


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Mean judge / guide / control improvement and deviation per experiment and ratio.

    Parameters
    ----------
    rows : sequence of dict
        Table rows.

    Returns
    -------
    dict
        Keyed by experiment (``a_ratio`` and ``e_novices`` rows by ``<experiment>_<ratio>``):
        the mean of every column but ``experiment``, ``novice`` and ``expert`` over the
        finite numbers (NaN if none), and ``n``, the number of rows.
    """
    out: dict[str, Any] = {}
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        k = r["experiment"]
        if k in PER_RATIO:
            k = f"{k}_{r['ratio']:g}"
        groups.setdefault(k, []).append(r)
    for k, rs in groups.items():
        out[k] = {
            c: _nanmean([r.get(c, np.nan) for r in rs])
            for c in table_columns(rs)
            if c not in ("experiment", "novice", "expert")
        }
        out[k]["n"] = len(rs)
    return out


def judge_overlap(judge: Any, trials: Sequence[Trajectory]) -> list[str] | None:
    """Trial ids among ``trials`` that the judge was trained on (None: not recorded).

    Parameters
    ----------
    judge : judge or SkillModel
        Its model's ``meta["training"]`` lists the training trial ids.
    trials : sequence of Trajectory
        The trials to check.

    Returns
    -------
    list of str or None
        In the order of ``trials``.
    """
    model = getattr(judge, "model", judge)
    meta = getattr(model, "meta", None)
    if not isinstance(meta, dict):
        return None
    seen = meta.get("training", {}).get("data", {}).get("trial_ids") or meta.get(
        "training", {}
    ).get("trial_ids")
    if seen is None:
        return None
    ids = set(seen)
    return [t.trial_id for t in trials if t.trial_id in ids]
