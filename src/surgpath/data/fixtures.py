"""Generators of data sets in the exact layouts of the real releases (for tests and benchmarks).

The project ships no third-party data: tests and benchmarks build their own copies here.

- :func:`write_jigsaws_release`: the JIGSAWS folder tree with random-walk kinematics written
  like the release (``%15.8f`` cells, 76 a row, LF), meta files with tab-separated empty
  fields and CRLF endings, and the release's flaws on request: files without a meta line,
  empty files, meta lines without a file.
- :func:`write_cataract_lmm_release`: Cataract-LMM tracking JSONs (pupil, cornea and tool
  boxes; frames where the tool is invisible or absent) and ``skill_scores.csv``, with the
  ground-truth tool path in mm so a loader can be checked against it.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation

from surgpath.data.cataract_lmm import CORNEA_DIAMETER_MM, SCORE_COLUMNS
from surgpath.data.jigsaws import GRS_ITEMS, N_COLUMNS, RATE_HZ, TASKS
from surgpath.io_utils import atomic_write_bytes, atomic_write_text

# self-reported skill of each JIGSAWS subject (as in the release: fixed per surgeon)
SUBJECT_LETTERS = {"B": "N", "C": "I", "D": "E", "E": "E", "F": "I", "G": "N", "H": "N", "I": "N"}
_GRS_MEAN = {"N": 11.0, "I": 17.0, "E": 19.0}


@dataclass
class JigsawsFixture:
    """A generated JIGSAWS tree and what was written into it.

    Attributes
    ----------
    root : Path
        The release folder.
    kinematics : dict
        Trial id -> (T, 76) values before formatting (only with ``keep_values``).
    meta : dict
        Trial id -> (skill letter, GRS total, six sub-scores) for every meta line written.
    no_meta, empty, meta_only : list of str
        Trials written without a meta line, as empty files, as a meta line only.
    n_bytes : int
        Total size of the kinematics files.
    """

    root: Path
    kinematics: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict[str, tuple[str, int, tuple[int, ...]]] = field(default_factory=dict)
    no_meta: list[str] = field(default_factory=list)
    empty: list[str] = field(default_factory=list)
    meta_only: list[str] = field(default_factory=list)
    n_bytes: int = 0


def random_walk_kinematics(n: int, rng: np.random.Generator) -> np.ndarray:
    """Plausible (T, 76) da Vinci kinematics: smooth random-walk tool tips and orientations.

    Positions (m) are smoothed random walks around a workspace centre, rotations are valid
    rotation matrices from a smoothed random angular velocity, velocities are the time
    derivatives at 30 Hz, gripper angles are smooth in about -0.5..1.5 rad.

    Parameters
    ----------
    n : int
        Number of samples ``T``.
    rng : numpy.random.Generator
        Source of randomness (the output is reproducible for a seeded generator).

    Returns
    -------
    ndarray, shape (n, 76)
        Four arms of 19 columns (master left/right, slave left/right) in the release's
        column order: position, rotation matrix, linear and angular velocity, gripper.
    """
    out = np.empty((n, N_COLUMNS))
    dt = 1.0 / RATE_HZ
    for b, scale in enumerate((0.2, 0.2, 0.04, 0.04)):  # master arms move ~5x the slaves
        off = 19 * b
        steps = gaussian_filter1d(rng.normal(0, 1, (n, 3)), 4.0, axis=0)
        pos = rng.normal(0, scale, 3) + np.cumsum(steps, axis=0) * scale * 0.01
        omega = gaussian_filter1d(rng.normal(0, 1, (n, 3)), 4.0, axis=0) * 0.5
        # orientation: a fixed start turned by the integrated rotation vector (valid matrices)
        rot = Rotation.from_rotvec(np.cumsum(omega * dt, axis=0)) * Rotation.from_rotvec(
            rng.normal(0, 1, 3)
        )
        mats = rot.as_matrix()
        grip = 0.5 + np.sin(np.cumsum(np.abs(omega[:, 0])) * dt * 3.0)
        out[:, off : off + 3] = pos
        out[:, off + 3 : off + 12] = mats.reshape(n, 9)
        out[:, off + 12 : off + 15] = np.gradient(pos, dt, axis=0)
        out[:, off + 15 : off + 18] = omega
        out[:, off + 18] = grip
    return out


def kinematics_text(values: np.ndarray, line_ending: str = "\n") -> bytes:
    """Format a (T, 76) array exactly like the JIGSAWS release (``%15.8f`` joined by spaces).

    Parameters
    ----------
    values : ndarray, shape (T, C)
        Rows of kinematics.
    line_ending : str
        Written after every row, including the last.

    Returns
    -------
    bytes
        The ASCII text of the kinematics file.
    """
    buf = io.StringIO()
    np.savetxt(buf, values, fmt="%15.8f", delimiter=" ", newline=line_ending)
    return buf.getvalue().encode("ascii")


def meta_line(trial_id: str, letter: str, grs: int, subs: Sequence[int]) -> str:
    """One meta-file line as in the release: tabs with empty fields, CRLF.

    Parameters
    ----------
    trial_id : str
        Trial name, e.g. ``"Knot_Tying_B001"``.
    letter : str
        Skill letter (``N``, ``I`` or ``E``).
    grs : int
        Global rating score.
    subs : sequence of int
        The GRS sub-scores, in :data:`GRS_ITEMS` order.

    Returns
    -------
    str
        ``trial_id``, empty field, letter, GRS, empty field and the sub-scores, separated
        by tabs and ended by ``\r\n``.
    """
    return f"{trial_id}\t\t{letter}\t{grs}\t\t" + "\t".join(str(s) for s in subs) + "\r\n"


def write_jigsaws_release(
    root: str | Path,
    tasks: Sequence[str] = ("Knot_Tying",),
    subjects: str = "BCDEFGHI",
    trials: Sequence[int] = (1, 2, 3, 4, 5),
    length: tuple[int, int] = (90, 180),
    seed: int = 0,
    no_meta: Sequence[str] = (),
    empty: Sequence[str] = (),
    meta_only: Sequence[str] = (),
    keep_values: bool = True,
) -> JigsawsFixture:
    """Write a JIGSAWS release tree (DESIGN.md §2 layout) with random-walk kinematics.

    Parameters
    ----------
    root : str or Path
        Destination folder (created).
    tasks : sequence of str
        Task folders to write (``Knot_Tying``, ``Needle_Passing``, ``Suturing``).
    subjects : str
        Subject letters (B..I); skill letters follow :data:`SUBJECT_LETTERS`.
    trials : sequence of int
        Trial numbers (1..5) per subject.
    length : (int, int)
        Range of samples per trial (uniform; 30 Hz).
    seed : int
        Random seed.
    no_meta : sequence of str
        Trial ids written with kinematics but no meta line.
    empty : sequence of str
        Trial ids written as empty kinematics files (their meta lines are kept).
    meta_only : sequence of str
        Trial ids with a meta line but no kinematics file.
    keep_values : bool
        Keep the written arrays in :attr:`JigsawsFixture.kinematics` (off for big sets).

    Returns
    -------
    JigsawsFixture
    """
    root = Path(root)
    rng = np.random.default_rng(seed)
    fx = JigsawsFixture(root=root)
    for task in tasks:
        if task not in TASKS:
            raise ValueError(f"unknown task {task!r}")
        kdir = root / task / "kinematics" / "AllGestures"
        kdir.mkdir(parents=True, exist_ok=True)
        lines = []
        for s in subjects:
            letter = SUBJECT_LETTERS[s]
            for k in trials:
                tid = f"{task}_{s}{k:03d}"
                subs = tuple(
                    int(v)
                    for v in np.clip(np.round(rng.normal(_GRS_MEAN[letter] / 6, 0.6, 6)), 1, 5)
                )
                if tid not in no_meta:
                    lines.append(meta_line(tid, letter, sum(subs), subs))
                    fx.meta[tid] = (letter, sum(subs), subs)
                else:
                    fx.no_meta.append(tid)
                if tid in meta_only:
                    fx.meta_only.append(tid)
                    continue
                path = kdir / f"{tid}.txt"
                if tid in empty:
                    atomic_write_bytes(path, b"")
                    fx.empty.append(tid)
                    continue
                n = int(rng.integers(length[0], length[1] + 1))
                values = random_walk_kinematics(n, rng)
                data = kinematics_text(values)
                atomic_write_bytes(path, data)
                fx.n_bytes += len(data)
                if keep_values:
                    fx.kinematics[tid] = values
        # the release ends its meta files with one blank CRLF line
        atomic_write_text(root / task / f"meta_file_{task}.txt", "".join(lines) + "\r\n")
    return fx


# ----------------------------------------------------------------------- Cataract-LMM
@dataclass
class CataractFixture:
    """A generated Cataract-LMM tree and its ground truth.

    Attributes
    ----------
    root : Path
        The release folder.
    truth_mm : dict
        Clip stem (``TR_0001_S1_P03``) -> (T, 2) tool position in mm relative to the pupil
        centre, scaled by the pupil box, NaN where the loader must report a gap.
    scores : dict
        Clip stem -> the six scores written for it (absent for clips without a score row).
    labels : dict
        Clip stem -> ``expert``/``novice`` by :data:`~surgpath.data.cataract_lmm.DEFAULT_THRESHOLD`.
    json_paths : dict
        Clip stem -> path of its tracking JSON.
    scores_path : Path
        ``skill_scores.csv``.
    """

    root: Path
    truth_mm: dict[str, np.ndarray] = field(default_factory=dict)
    scores: dict[str, dict[str, float]] = field(default_factory=dict)
    labels: dict[str, str] = field(default_factory=dict)
    json_paths: dict[str, Path] = field(default_factory=dict)
    scores_path: Path | None = None


def write_cataract_lmm_release(
    root: str | Path,
    n_clips: int = 4,
    seed: int = 0,
    fps: float = 30.0,
    seconds: float = 3.0,
    tool_id: str = "capsulorhexis_forceps",
    second_tool: str | None = None,
    unscored: Sequence[int] = (),
    orphan_scores: int = 0,
) -> CataractFixture:
    """Write Cataract-LMM capsulorhexis tracking JSONs and ``skill_scores.csv``.

    Each clip: a pupil whose centre drifts and whose box grows and shrinks (zoom), a cornea
    box around it, and a tool tracing a 5.5 mm capsulorhexis circle (in mm relative to the
    pupil centre, scaled by the pupil box size as ``CORNEA_DIAMETER_MM``). Every 7th frame
    the tool is ``visible: false``, every 11th frame it is absent from the list, and one frame
    has the pupil invisible: all gaps. Clips alternate expert-like (mean score ~4.2) and
    novice-like (~3.1).

    Parameters
    ----------
    root : str or Path
        Destination (created).
    n_clips : int
        Number of clips (``TR_0001_S1_P03`` ...; odd clip ids at site S1, even at S2).
    seed : int
        Random seed.
    fps, seconds : float
        Frame rate and clip length.
    tool_id : str
        The tool's ``instrument_id``.
    second_tool : str, optional
        Also write a second, less visible tool with this id (only in half the frames).
    unscored : sequence of int
        Clip numbers (1-based) left out of ``skill_scores.csv``.
    orphan_scores : int
        Extra score rows naming clips that have no JSON.

    Returns
    -------
    CataractFixture
    """
    root = Path(root)
    rng = np.random.default_rng(seed)
    fx = CataractFixture(root=root)
    n = round(seconds * fps)
    rows = []
    for c in range(1, n_clips + 1):
        site = "S1" if c % 2 else "S2"
        stem = f"TR_{c:04d}_{site}_P03"
        t = np.arange(n) / fps
        # tool path in mm relative to the pupil centre
        theta = 2 * np.pi * t / seconds + rng.uniform(0, 2 * np.pi)
        radius = 2.75 + 0.2 * np.sin(3 * theta)
        tool_mm = np.column_stack([radius * np.cos(theta), radius * np.sin(theta)])
        # pupil in pixels: drifting centre, zooming size
        centre = np.column_stack(
            [360 + 15 * np.sin(0.7 * t) + rng.normal(0, 0.5, n), 288 + 10 * np.cos(0.5 * t)]
        )
        size = 300 * (1 + 0.15 * np.sin(0.9 * t + rng.uniform(0, 6)))
        aspect = 1.05  # box width / height; the loader's size is their mean
        w, h = size * 2 * aspect / (1 + aspect), size * 2 / (1 + aspect)
        tip = centre + tool_mm / CORNEA_DIAMETER_MM * size[:, None]
        truth = tool_mm.copy()
        entries = []
        for i in range(n):
            pupil_visible = i != n // 2
            insts = [
                {
                    "instrument_id": "pupil",
                    "bbox": [centre[i, 0] - w[i] / 2, centre[i, 1] - h[i] / 2, w[i], h[i]],
                    "center_point": [centre[i, 0], centre[i, 1]],
                    "confidence": 0.99,
                    "visible": pupil_visible,
                },
                {
                    "instrument_id": "cornea",
                    "bbox": [
                        centre[i, 0] - 0.8 * w[i],
                        centre[i, 1] - 0.8 * h[i],
                        1.6 * w[i],
                        1.6 * h[i],
                    ],
                    "center_point": [centre[i, 0], centre[i, 1]],
                    "confidence": 0.97,
                    "visible": True,
                },
            ]
            tool_absent = i % 11 == 5
            tool_visible = i % 7 != 3
            if not tool_absent:
                insts.append(
                    {
                        "instrument_id": tool_id,
                        "bbox": [tip[i, 0] - 20, tip[i, 1] - 30, 40, 60],
                        "center_point": [tip[i, 0], tip[i, 1]],
                        "confidence": float(rng.uniform(0.6, 0.95)),
                        "visible": tool_visible,
                    }
                )
            if second_tool is not None and i % 2 == 0:
                insts.append(
                    {
                        "instrument_id": second_tool,
                        "bbox": [100.0, 100.0, 30.0, 30.0],
                        "center_point": [115.0, 115.0],
                        "confidence": 0.5,
                        "visible": True,
                    }
                )
            if tool_absent or not tool_visible or not pupil_visible:
                truth[i] = np.nan
            entries.append(
                {
                    "frame_index": i + 1,
                    "timestamp": round((i + 1) / fps, 6),
                    "instruments": insts,
                }
            )
        doc = {
            "clip_info": {
                "clip_id": f"{c:04d}",
                "site": site,
                "phase": "P03",
                "total_frames": n,
                "fps": fps,
            },
            "tracking_data": entries,
        }
        folder = root / "4_Instrument_Tracking" / "annotations" / f"TR_{site}_{c:04d}_P03"
        path = folder / f"{stem}.json"
        atomic_write_text(path, json.dumps(doc, indent=1) + "\n")
        fx.json_paths[stem] = path
        fx.truth_mm[stem] = truth
        expert = c % 2 == 1
        scores = {
            k: float(np.clip(round(rng.normal(4.2 if expert else 3.1, 0.25), 2), 1, 5))
            for k in SCORE_COLUMNS
        }
        if c not in unscored:
            fx.scores[stem] = scores
            fx.labels[stem] = "expert" if np.mean(list(scores.values())) >= 3.65 else "novice"
            rows.append([f"SK_{c:04d}_{site}_P03", *(f"{scores[k]:.2f}" for k in SCORE_COLUMNS)])
    for j in range(orphan_scores):
        rows.append([f"SK_{9000 + j:04d}_S1_P03", *(["3.50"] * len(SCORE_COLUMNS))])
    buf = io.StringIO()
    wr = csv.writer(buf, lineterminator="\n")
    wr.writerow(["clip_key", *SCORE_COLUMNS])
    wr.writerows(rows)
    fx.scores_path = root / "5_Skill_Assessment" / "annotations" / "skill_scores.csv"
    atomic_write_text(fx.scores_path, buf.getvalue())
    return fx


__all__ = [
    "GRS_ITEMS",
    "SUBJECT_LETTERS",
    "CataractFixture",
    "JigsawsFixture",
    "kinematics_text",
    "meta_line",
    "random_walk_kinematics",
    "write_cataract_lmm_release",
    "write_jigsaws_release",
]
