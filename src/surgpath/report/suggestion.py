"""The HTML report of one suggested path (``surgpath suggest --report``), for a trainee.

What was constructed from what, the skill level by the guide and by every independent judge
beside its controls, the motion indicators before and after, the intent deviation, the
figure of both paths, the caveats; self-contained (the figure embedded).
"""

from __future__ import annotations

import html
import json
import math
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import is_finite_number
from surgpath.report.html import Figure, Section, format_number, write_report
from surgpath.report.suggestion_sections import (
    NAN,
    _arm_section,
    _cap,
    _deviation_section,
    _indicator_section,
    _least_expert_section,
    _num,
    _plausibility_section,
    _skill_section,
    expert_indicators,
    judge_title,
    plain_summary,
    skill_summary,
)
from surgpath.trajectory import Trajectory

PAGE_LEGEND_BASE = "your path"  # what the figure's legend calls the trainee's path


def figure_caption(lowpass: bool) -> str:
    """The caption of the page's figure, in the words of its legend.

    The figure is :func:`surgpath.transfer.experiments.plot_paths` with ``base_label`` set
    to :data:`PAGE_LEGEND_BASE`: its legend says "your path", "suggested" and "your path
    low-passed at ... Hz (same tremor)".

    Parameters
    ----------
    lowpass : bool
        Whether the matched low-pass is drawn (dashed).

    Returns
    -------
    str

    Examples
    --------
    >>> figure_caption(False)  # doctest: +ELLIPSIS
    'Your path and the suggested path ("suggested"): the x-y plane, ...'
    """
    text = (
        'Your path and the suggested path ("suggested"): the x-y plane, x(t), y(t), the speed '
        "(whole, and a few seconds around the largest change), and how far the suggestion is "
        'from your path over time ("distance from the base path").'
    )
    if lowpass:
        text += (
            ' Dashed, "your path low-passed ... (same tremor)": your path through a plain '
            "low-pass filter that removes as much tremor (its cut-off in the legend), for "
            "comparison."
        )
    return text


def how_it_was_changed(record: Mapping[str, Any]) -> str:
    """The intro's sentence on what the optimiser may change, in plain words.

    Parameters
    ----------
    record : mapping
        The provenance (``construction``: ``correction_cap``, ``band_edges``; ``scale_kind``).

    Returns
    -------
    str
    """
    c = record.get("construction") or {}
    scale = str(record.get("scale_kind") or "length scale").replace("_", " ")
    cap = c.get("correction_cap")
    edges = c.get("band_edges") or []
    floor = f" (below {float(edges[0]):g} Hz)" if edges and is_finite_number(edges[0]) else ""
    capped = f", at most {100 * float(cap):g} % of the {scale}" if is_finite_number(cap) else ""
    return (
        "The suggestion keeps your timing and route: only smooth changes were made. Each "
        "frequency band of your motion (e.g. the 6-12 Hz shaking of tremor) was turned down "
        f"by its own slowly varying factor, and a small, slow correction{floor}{capped}, was "
        "added to where the tool is; no single sample was moved on its own."
    )


def _read_judge_report(folder: str | Path) -> dict[str, Any] | None:
    """A judge's ``report.json`` with the fields the page reads checked for their type.

    Parameters
    ----------
    folder : str or Path
        The judge's model folder.

    Returns
    -------
    dict or None
        The report; None when the folder has none.

    Raises
    ------
    SurgpathInputError
        Unreadable (not UTF-8 JSON), not an object, or a field the page reads of the wrong
        type or range (``protocol`` text; ``overall`` an object whose ``trial_accuracy``
        and ``roc_auc`` are numbers in [0, 1] and ``n_trials`` a whole number >= 1, each
        or null); the message names the field, the error the file.
    """
    from surgpath.io_utils import is_finite_number, is_whole_number
    from surgpath.skill.store import REPORT, _kind, load_report

    path = Path(folder) / REPORT
    rep = load_report(folder)  # not UTF-8 or not JSON: a one-line error of its own
    if rep is None:
        return None
    if not isinstance(rep, dict):
        raise SurgpathInputError(f"report.json must be a JSON object, got {_kind(rep)}", path=path)
    protocol = rep.get("protocol")
    if protocol is not None and not isinstance(protocol, str):
        raise SurgpathInputError(f"protocol must be text, got {_kind(protocol)}", path=path)
    overall = rep.get("overall")
    if overall is None:
        return rep
    if not isinstance(overall, dict):
        raise SurgpathInputError(f"overall must be a JSON object, got {_kind(overall)}", path=path)
    for key in ("trial_accuracy", "roc_auc"):
        v = overall.get(key)
        if v is not None and not (is_finite_number(v) and 0 <= v <= 1):
            raise SurgpathInputError(
                f"overall.{key} must be a number in [0, 1], got {_kind(v)}", path=path
            )
    n = overall.get("n_trials")
    if n is not None and not (is_whole_number(n) and n >= 1):
        raise SurgpathInputError(
            f"overall.n_trials must be a whole number >= 1, got {_kind(n)}", path=path
        )
    return rep


def _judge_accuracy(folder: str) -> str | None:
    """The judge's own accuracy in words; None when its folder holds no report (or the
    report gives no accuracy). :class:`SurgpathInputError` or ``OSError`` when its
    ``report.json`` cannot be read or has a field of the wrong type."""
    rep = _read_judge_report(folder)
    if rep is None:
        return None
    overall = rep.get("overall") or {}
    acc = overall.get("trial_accuracy")
    if acc is None:
        return None
    n = overall.get("n_trials")
    auc = overall.get("roc_auc")
    return (
        f"{100 * float(acc):.0f} % of "
        + (f"{int(n)} held-out trials" if n is not None else "its held-out trials")
        + f" ({html.escape(str(rep.get('protocol') or 'cross-validation'))}"
        + (f", ROC AUC {float(auc):.2f}" if auc is not None else "")
        + ")"
    )


def _is_synthetic(traj: Trajectory) -> bool:
    meta = traj.meta or {}
    prov = meta.get("provenance")
    return meta.get("source") == "synthetic" or (isinstance(prov, Mapping) and "synthetic" in prov)


def page_caveats(
    ev: Mapping[str, Any],
    record: Mapping[str, Any],
    novice: Trajectory,
    experts: Sequence[Trajectory] | None = None,
) -> list[str]:
    """The caveats of the trainee page, from the evaluation and the construction record.

    Parameters
    ----------
    ev : mapping
        The evaluation.
    record : mapping
        The provenance: ``construction`` (``deviation_budget``, ``seed``), ``scale``,
        ``scale_kind``, ``steps_run``, ``stop_reason``, ``skill_reduction``,
        ``judge_models`` (name to folder: a folder's ``report.json`` gives the judge's own
        accuracy).
    novice : Trajectory
        The trainee's path (synthetic when its metadata says ``source: synthetic``).
    experts : sequence of Trajectory, optional
        The expert paths, likewise.

    Returns
    -------
    list of str
        HTML sentences.
    """
    out = [
        "A path optimised against a network can fool that network with changes too small to "
        "matter (an adversarial example): read the judges and their controls before the guide."
    ]
    experts = list(experts or [])
    expert_paths = "the expert path" if len(experts) == 1 else "the expert paths"
    synthetic = [
        who
        for who, trajs in (("your path", [novice]), (expert_paths, experts))
        if trajs and all(_is_synthetic(t) for t in trajs)
    ]
    if synthetic:
        out.append(
            f"The data are synthetic: {' and '.join(synthetic)} "
            + ("were" if len(synthetic) > 1 or synthetic[0].endswith("s") else "was")
            + " made by the surgpath generator, not recorded from a surgeon. The numbers show "
            "how the method behaves, not how a real trainee would."
        )
    c = record.get("construction") or {}
    bits = []
    if is_finite_number(c.get("seed")):
        bits.append(f"seed {int(c['seed'])}")
    if is_finite_number(record.get("steps_run")):
        bits.append(f"{int(record['steps_run'])} steps")
    if record.get("stop_reason"):
        bits.append(f"stop: {html.escape(str(record['stop_reason']))}")
    out.append(
        "This suggestion is one construction"
        + (f" ({', '.join(bits)})" if bits else "")
        + ": the optimiser ends in a flat valley of its loss, so a change as small as "
        "rounding (another seed, another machine's arithmetic) gives a slightly different "
        "path with similar, not equal, numbers. Read the direction of each change, not its "
        "last digit."
    )
    judges = list((ev.get("judges") or {}).keys())
    folders = record.get("judge_models") or {}
    unknown = []
    for i, name in enumerate(judges):
        title = judge_title(name, i, len(judges))
        try:
            acc = _judge_accuracy(folders[name]) if isinstance(folders.get(name), str) else None
        except (SurgpathInputError, OSError) as err:
            out.append(
                f"How often {title} is right on its own could not be read from its model "
                f"folder ({html.escape(str(err))}): its random and low-pass controls are what "
                "give its rating a meaning."
            )
            continue
        if acc:
            out.append(
                f"{_cap(title)} is itself right on {acc} of its own evaluation: that is how "
                "far its rating of a single path can be trusted."
            )
        else:
            unknown.append(title)
    if len(unknown) == 1:
        out.append(
            f"How often {unknown[0]} is right on its own is not recorded with it (its model "
            "folder holds no evaluation report): its random and low-pass controls are what "
            "give its rating a meaning."
        )
    elif unknown:
        out.append(
            f"How often {' and '.join(unknown)} are right on their own is not "
            "recorded with them (their model folders hold no evaluation report): their random "
            "and low-pass controls are what give their ratings a meaning."
        )
    budget = c.get("deviation_budget")
    if is_finite_number(budget) and budget > 0:
        scale_kind = str(record.get("scale_kind") or "length scale").replace("_", " ")
        scale = record.get("scale")
        from surgpath.transfer.honesty import TO_MM

        d = ev.get("deviation") or {}
        k = TO_MM.get(novice.units, 1.0)  # the deviation's units: mm for a metric path
        units = html.escape(str(d.get("units", "")))
        mm = (
            f", {format_number(float(budget) * float(scale) * k)} {units}"
            if is_finite_number(scale)
            else ""
        )
        got = _num(d, "mean_pupil_fraction")
        out.append(
            f"The intent budget: the suggestion's mean distance from your path is held below "
            f"{100 * float(budget):g} % of the {scale_kind}{mm} (a steep penalty beyond it), "
            "so it stays your movement; a larger change, however expert, is not offered"
            + (f" (here {format_number(100 * got)} %)." if is_finite_number(got) else ".")
        )
    pull = record.get("skill_reduction")
    if isinstance(pull, int | float) and math.isfinite(pull) and pull < 0.1:
        out.append(
            f"The expert statistics hardly pulled the path (the skill loss fell by "
            f"{100 * pull:.0f} %): at this b/a the decision loss holds it at the trainee's."
        )
    return out


def build_suggestion_report(
    path: str | Path,
    novice: Trajectory,
    suggestion: Trajectory,
    evaluation: dict[str, Any],
    record: dict[str, Any],
    experts: Sequence[Trajectory] | None = None,
) -> Path:
    """Write the report of one suggested path.

    Parameters
    ----------
    path : str or Path
        The HTML file (written atomically).
    novice, suggestion : Trajectory
        The trainee's path and the suggestion (same channels and times).
    evaluation : dict
        :func:`surgpath.transfer.honesty.evaluate_suggestion` of the two.
    record : dict
        Provenance (models, files, construction parameters, versions), shown as-is.
    experts : sequence of Trajectory, optional
        The reference's expert paths: their indicators are shown beside the trainee's, with
        whether the suggestion moved each one toward them.

    Returns
    -------
    Path
    """
    from surgpath.transfer.experiments import plot_paths

    c = record.get("construction", {})
    ratio = c.get("ratio", NAN)
    intro = Section("What was done")
    teacher = record.get("expert_reference") or ", ".join(record.get("expert_files") or [])
    intro.paragraphs.append(
        f"The trainee's path <code>{html.escape(str(record.get('novice_file', '')))}</code> "
        f"({novice.n_samples} samples, {novice.duration:.1f} s) was optimised towards the "
        f"expert statistics of <code>{html.escape(str(teacher))}</code> through the guide "
        f"model <code>{html.escape(str(record.get('guide_model', '')))}</code>"
        + (f" at b/a = {float(ratio):g}" if is_finite_number(ratio) else "")
        + (
            f" ({record['steps_run']} Adam steps, stop: "
            f"{html.escape(str(record.get('stop_reason', '')))})"
            if "steps_run" in record
            else ""
        )
        + ". "
        + how_it_was_changed(record)
    )
    expert = expert_indicators(experts, novice, suggestion.channels) if experts else None
    intro.paragraphs.extend(skill_summary(evaluation))
    intro.paragraphs.extend(plain_summary(evaluation, expert))
    sections = [intro, _skill_section(evaluation),
                _indicator_section(evaluation, novice.units, expert),
                _deviation_section(evaluation)]  # fmt: skip
    worst = _least_expert_section(evaluation)
    if worst is not None:
        sections.insert(2, worst)
    arms = _arm_section(novice, suggestion)
    if arms is not None:
        sections.insert(len(sections) - 1, arms)  # before the deviation
    if isinstance(record.get("plausibility"), Mapping):
        sections.append(_plausibility_section(record["plausibility"]))
    caveats = Section("Caveats")
    caveats.caveats.extend(page_caveats(evaluation, record, novice, experts))
    repro = Section("Reproducibility")
    repro.paragraphs.append(
        "<pre>" + html.escape(json.dumps(record, indent=2, default=str)) + "</pre>"
    )
    with tempfile.TemporaryDirectory() as tmp:
        title = "trainee and suggestion"
        if is_finite_number(ratio):
            title = f"b/a = {float(ratio):g}: {title}"
        fc = (evaluation.get("lowpass") or {}).get("cutoff_hz")  # the matched control's
        drawn = is_finite_number(fc)
        fig = plot_paths(
            novice, suggestion, title, Path(tmp) / "paths.png",
            lowpass_hz=fc if drawn else None, base_label=PAGE_LEGEND_BASE,
        )  # fmt: skip
        sections.insert(
            1,
            Section(
                "The two paths",
                figures=[
                    Figure(
                        fig,
                        figure_caption(drawn),
                    )
                ],
            ),
        )
        return write_report(
            path,
            f"surgpath: suggested path for {novice.trial_id or 'the trainee'}",
            [*sections, caveats, repro],
            footer="Generated by surgpath suggest; the figure is embedded.",
        )


def write_suggestion_report(
    path: str | Path,
    guide_model: Any,
    novice: Trajectory,
    suggestion: Trajectory,
    judges: Any | None = None,
    record: dict[str, Any] | None = None,
) -> Path:
    """Evaluate a suggestion (guide, judges, controls, indicators) and write its report.

    For callers that hold a suggestion but not its evaluation (the desktop tool: a path
    computed in the app, or loaded from ``surgpath suggest``).

    Parameters
    ----------
    path : str or Path
        The HTML file.
    guide_model : SkillModel or Guide
        The model that guided the suggestion (or the one to rate it by).
    novice, suggestion : Trajectory
        Finite paths with the same channels and times.
    judges : judge, sequence or mapping of judges, optional
        Independent judges (:func:`surgpath.transfer.judge.judges_dict`).
    record : dict, optional
        Provenance to show (models, files, parameters); library versions are added.

    Returns
    -------
    Path
    """
    from surgpath.io_utils import library_versions
    from surgpath.transfer.guide import as_guide
    from surgpath.transfer.honesty import evaluate_suggestion

    ev = evaluate_suggestion(as_guide(guide_model), judges, novice, suggestion)
    rec = {**(record or {}), "versions": library_versions()}
    return build_suggestion_report(path, novice, suggestion, ev, rec)
