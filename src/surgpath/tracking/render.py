"""Synthetic capsulorhexis microscope videos with ground truth (``surgpath synth video``).

:func:`render_video` writes a 720x576 H.264 MP4 (PyAV/libx264, yuv420p) of an eye under the
microscope: iris, pupil with the red fundus reflex, limbus, sclera (see
:mod:`~surgpath.tracking.render_eye`); a cystotome entering through the corneal incision whose
TIP follows a synthetic capsulorhexis trajectory from
:func:`surgpath.data.synthetic.generate_trial` (see :mod:`~surgpath.tracking.render_tool`);
corneal (Purkinje) reflections that move with the eye and the microscope; slow zoom and pan
drift of the microscope (the pupil box changes size); small eye movements (drift and
micro-saccades); brightness flicker, vignetting, sensor noise, motion blur and H.264
compression. Everything is drawn from one seed.

Beside ``OUT.mp4`` it writes

* ``OUT.truth.csv``: the columns of :data:`TRUTH_COLUMNS`,
  ``frame,pupil_x,pupil_y,pupil_w,pupil_h,tool_x,tool_y,tool_w,tool_h,tip_x,tip_y``,
  in pixels, one row per frame. The pupil box is the bounding box of the (circular) pupil,
  top-left corner + size. The **tool box** is a ``tool_box_px`` x ``tool_box_px`` square
  (default 40) *centred on the true tip point*, constant in size; ``tip_x, tip_y`` is the
  sharp end of the instrument.
* ``OUT.trajectory.csv`` (+ ``OUT.trajectory.json``): the tip path used, in mm, channels ``x, y``
  relative to the pupil centre in image axes (x right, y down), one sample per frame. The tip
  in pixels is ``pupil centre + (x, y) * pupil_w / pupil_diameter_mm``.
* ``OUT.json``: seed, parameters, trajectory metadata, file hashes and library versions.

Coordinates are continuous pixel coordinates in which pixel ``(i, j)`` has its centre at
``x = j, y = i`` (OpenCV's convention).
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import shutil
import tempfile
import time
from dataclasses import asdict, dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import (
    atomic_write_json,
    atomic_write_text,
    library_versions,
    read_marked_json,
    sha256_file,
)
from surgpath.progress import ProgressCallback, report
from surgpath.tracking.kinematics import CORNEAL_DIAMETER_MM
from surgpath.tracking.render_tool import ToolStyle
from surgpath.trajectory import Trajectory, write_trajectory

__all__ = [
    "TRUTH_COLUMNS",
    "RenderResult",
    "SceneParams",
    "check_video_outputs",
    "read_truth",
    "render_video",
    "truth_path_for",
    "video_output_paths",
    "video_sidecar",
]

TRUTH_COLUMNS = (
    "frame",
    "pupil_x",
    "pupil_y",
    "pupil_w",
    "pupil_h",
    "tool_x",
    "tool_y",
    "tool_w",
    "tool_h",
    "tip_x",
    "tip_y",
)
SIDECAR_FORMAT = "surgpath-synthetic-video"
SIDECAR_VERSION = 1
CORNEA_DIAMETER_MM = CORNEAL_DIAMETER_MM  # mean horizontal corneal (limbus) diameter
_CONTAINERS = {".mp4": "mp4", ".mov": "mov", ".mkv": "matroska"}


@dataclass(frozen=True)
class SceneParams:
    """Everything about the scene that is not the trajectory (pixel sizes at zoom 1).

    Attributes
    ----------
    width, height : int
        Frame size (the paper's microscope: 720 x 576).
    pupil_diameter_px : float
        Pupil diameter at zoom 1.
    zoom_amplitude : float
        Peak relative zoom drift of the microscope (0.08: the pupil box changes by +-8 %).
    pan_px : float
        Peak slow pan of the microscope, px.
    eye_drift_px : float
        Peak slow eye drift, px.
    saccade_rate_hz, saccade_px : float
        Rate and size (s.d.) of small eye jumps.
    torsion_deg : float
        Peak slow eye rotation (the iris texture turns; the pupil stays a circle).
    n_reflections : int
        Corneal reflections of the microscope light (Purkinje images).
    noise_sd : float
        Sensor noise standard deviation, grey levels.
    flicker : float
        Relative brightness flicker of the illumination.
    vignette : float
        Darkening at the frame corners (0..1).
    crf : int
        libx264 constant rate factor (quality; 18 very good .. 28 poor).
    preset : str
        libx264 speed preset.
    gop_seconds : float
        Keyframe interval.
    tool_box_px : int
        Side of the ground-truth tool box, centred on the tip.
    draw_tool : bool
        Draw the instrument (False: the same scene without it, e.g. for background checks;
        the truth still gives where the tip would be).
    """

    width: int = 720
    height: int = 576
    pupil_diameter_px: float = 250.0
    zoom_amplitude: float = 0.08
    pan_px: float = 22.0
    eye_drift_px: float = 6.0
    saccade_rate_hz: float = 0.35
    saccade_px: float = 2.5
    torsion_deg: float = 1.5
    n_reflections: int = 3
    noise_sd: float = 2.5
    flicker: float = 0.02
    vignette: float = 0.42
    crf: int = 23
    preset: str = "superfast"
    gop_seconds: float = 1.0
    tool_box_px: int = 40
    draw_tool: bool = True


@dataclass
class RenderResult:
    """What :func:`render_video` wrote.

    Attributes
    ----------
    video_path, truth_path, trajectory_path, sidecar_path : Path
    trajectory : Trajectory
        The tip path rendered (mm, relative to the pupil centre), one sample per frame.
    n_frames : int
    fps : float
    seconds_elapsed : float
        Wall time of the rendering (texture, frames, encoding, files).
    truth : ndarray, shape (n_frames, 11)
        The ground-truth table (columns :data:`TRUTH_COLUMNS`).
    """

    video_path: Path
    truth_path: Path
    trajectory: Trajectory
    trajectory_path: Path
    sidecar_path: Path
    n_frames: int
    fps: float
    seconds_elapsed: float
    truth: np.ndarray = field(repr=False)


def truth_path_for(video_path: str | os.PathLike[str]) -> Path:
    """The ground-truth CSV of a video: ``<stem>.truth.csv`` beside it.

    Parameters
    ----------
    video_path : str or path-like
        The rendered video.

    Returns
    -------
    Path
        The CSV path in the video's folder (the file need not exist).
    """
    p = Path(video_path)
    return p.with_name(p.stem + ".truth.csv")


def video_sidecar(
    video_path: str | os.PathLike[str], video_sha256: str | None = None
) -> dict | None:
    """The sidecar :func:`render_video` wrote for this very video, or None.

    ``<stem>.json`` beside the video counts only when it is a synthetic-video sidecar
    (``format``) that names this video (``files.video``) and records its SHA-256
    (``video_sha256``): a trajectory sidecar written over it, or the sidecar of another
    render that kept the name, is not this video's.

    Parameters
    ----------
    video_path : str or path-like
        A video.
    video_sha256 : str, optional
        The video's hash when the caller has it (else the file is hashed, once the sidecar
        looks like one).

    Returns
    -------
    dict or None
        The sidecar; None for any other video or file (no sidecar, another JSON, an
        unreadable file, another video's record).

    Examples
    --------
    >>> video_sidecar("no/such/video.mp4") is None
    True
    """
    p = Path(video_path)
    info, why = read_marked_json(p.with_name(p.stem + ".json"), SIDECAR_FORMAT)
    if info is None or why:
        return None
    files = info.get("files")
    if not isinstance(files, dict) or files.get("video") != p.name:
        return None
    recorded = info.get("video_sha256")
    if not isinstance(recorded, str):
        return None
    if video_sha256 is None:
        try:
            video_sha256 = sha256_file(p)
        except OSError:
            return None
    return info if recorded == video_sha256 else None


def video_output_paths(video_path: str | os.PathLike[str]) -> dict[str, Path]:
    """Every file :func:`render_video` writes for ``video_path``.

    Parameters
    ----------
    video_path : str or path-like
        The video.

    Returns
    -------
    dict
        ``video``, ``truth`` (``<stem>.truth.csv``), ``trajectory`` (``<stem>.trajectory.csv``),
        ``trajectory_sidecar`` (``<stem>.trajectory.json``) and ``sidecar`` (``<stem>.json``).

    Examples
    --------
    >>> sorted(p.name for p in video_output_paths("d/clip.mp4").values())
    ['clip.json', 'clip.mp4', 'clip.trajectory.csv', 'clip.trajectory.json', 'clip.truth.csv']
    """
    p = Path(video_path)
    return {
        "video": p,
        "truth": truth_path_for(p),
        "trajectory": p.with_name(p.stem + ".trajectory.csv"),
        "trajectory_sidecar": p.with_name(p.stem + ".trajectory.json"),
        "sidecar": p.with_name(p.stem + ".json"),
    }


def _container_format(out: Path) -> str:
    """The container PyAV writes for ``out``'s suffix, or the one-line refusal."""
    container_format = _CONTAINERS.get(out.suffix.lower())
    if container_format is None:
        raise SurgpathInputError(
            f"the video must end in one of {', '.join(_CONTAINERS)} (got {out.suffix or 'none'})",
            path=out,
        )
    return container_format


def check_video_outputs(video_path: str | os.PathLike[str], overwrite: bool = False) -> Path:
    """Refuse, before rendering, outputs that would replace files of something else.

    The files of :func:`video_output_paths` may replace an earlier render of this very video
    (its sidecar names the video and records its hash, :func:`video_sidecar`); any other
    existing file there (another trajectory's ``<stem>.json`` sidecar, a recorded video, a
    stale render) only with ``overwrite``. A folder at any of them is always refused.

    Parameters
    ----------
    video_path : str or path-like
        The video to render.
    overwrite : bool
        Replace such other files.

    Returns
    -------
    Path
        ``video_path``.

    Raises
    ------
    SurgpathInputError
        A video name that is no container's (``.avi``), a folder at an output path, or
        (without ``overwrite``) an existing file that is not from an earlier render of this
        video, named in the message.
    """
    _container_format(Path(video_path))  # a name that is refused anyway is said first
    paths = video_output_paths(video_path)
    for q in paths.values():
        if q.is_dir():
            raise SurgpathInputError("is a folder; give a file name to write", path=q)
    if overwrite or video_sidecar(paths["video"]) is not None:
        return paths["video"]
    existing = [q for q in paths.values() if q.exists() or q.is_symlink()]
    if existing:
        more = f" (and {len(existing) - 1} more of the outputs)" if len(existing) > 1 else ""
        raise SurgpathInputError(
            f"exists and is not from an earlier render of {paths['video'].name}{more}; "
            "not overwritten (use --overwrite to replace it)",
            path=existing[0],
        )
    return paths["video"]


def _replace_together(files: list[tuple[Path, Path]], aside: Path) -> None:
    """Rename every complete ``(temporary, destination)`` pair into place, or none.

    Each destination's earlier file is first moved into ``aside`` (a folder on the same file
    system); when a later rename fails, the files already placed are removed and the earlier
    ones put back, so a failure leaves the destinations as they were.
    """
    moved: list[tuple[Path, Path | None]] = []  # (destination, its earlier file moved aside)
    placed: list[Path] = []
    try:
        for k, (tmp, dest) in enumerate(files):
            old = None
            if dest.exists() or dest.is_symlink():
                old = aside / f".old-{k}-{dest.name}"
                os.replace(dest, old)
            moved.append((dest, old))
            os.replace(tmp, dest)
            placed.append(dest)
    except BaseException:
        for dest, old in reversed(moved):
            with contextlib.suppress(OSError):
                if dest in placed:
                    os.unlink(dest)
                if old is not None:
                    os.replace(old, dest)
        raise


def rendered_pupil_diameter_mm(
    video_path: str | os.PathLike[str], video_sha256: str | None = None
) -> float | None:
    """The real pupil diameter of a video rendered by :func:`render_video`, from its sidecar.

    Parameters
    ----------
    video_path : str or path-like
        A video; its sidecar is ``<stem>.json`` beside it (see :func:`video_sidecar`:
        it must record this video's name and hash).
    video_sha256 : str, optional
        The video's hash, if known (saves hashing it again).

    Returns
    -------
    float or None
        ``pupil_diameter_mm`` of this video's synthetic-video sidecar; None for any other
        video (no sidecar, another JSON, an unreadable file, the sidecar of another video
        or a value that is not a positive number): recorded videos carry no such record,
        and the caller keeps its default.

    Examples
    --------
    >>> rendered_pupil_diameter_mm("no/such/video.mp4") is None
    True
    """
    info = video_sidecar(video_path, video_sha256)
    if info is None:
        return None
    value = info.get("pupil_diameter_mm")
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) and value > 0 else None


# ---------------------------------------------------------------------- trajectory
def _trial_trajectory(skill: float, seed: int, fps: float) -> Trajectory:
    from surgpath.data.synthetic import generate_trial

    return generate_trial(skill, seed, rate=fps)


def _fit_trajectory(traj: Trajectory, n_frames: int, fps: float) -> tuple[np.ndarray, str]:
    """The tip path (mm) at each frame time: resampled, cut or extended back and forth."""
    if traj.units != "mm":
        raise SurgpathInputError(f"the tip trajectory must be in mm, not {traj.units!r}")
    xy = traj.select(("x", "y")).data
    if not np.all(np.isfinite(xy)):
        raise SurgpathInputError("the tip trajectory has gaps (NaN); fill them first")
    if abs(traj.rate - fps) > 1e-9:
        t_new = np.arange(math.floor(traj.duration * fps), dtype=np.float64) / fps
        t_new = t_new[t_new <= traj.times[-1]]
        xy = np.column_stack([np.interp(t_new, traj.times, xy[:, k]) for k in range(2)])
    how = "cut" if len(xy) >= n_frames else "extended back and forth"
    while len(xy) < n_frames:  # play it backwards, then forwards again: no jump
        xy = np.concatenate([xy, xy[::-1][1:]])
    return xy[:n_frames].copy(), how


# ---------------------------------------------------------------------- motion
def _smooth_signal(
    rng: np.random.Generator, t: np.ndarray, dims: int, fmin: float, fmax: float
) -> np.ndarray:
    """A smooth random signal, peak about 1: a sum of sinusoids of random low frequency."""
    k = 5
    freqs = np.exp(rng.uniform(math.log(fmin), math.log(fmax), size=(k, dims)))
    phases = rng.uniform(0, 2 * math.pi, size=(k, dims))
    amps = rng.uniform(0.4, 1.0, size=(k, dims))
    amps /= amps.sum(axis=0, keepdims=True)
    return np.sum(amps[None] * np.sin(2 * math.pi * freqs[None] * t[:, None, None] + phases), 1)


def _saccades(
    rng: np.random.Generator, t_end: float, rate: float, size: float
) -> tuple[np.ndarray, np.ndarray]:
    n = int(rng.poisson(rate * t_end))
    return np.sort(rng.uniform(0, t_end, n)), rng.normal(0, size, (n, 2))


class _Motion:
    """Microscope and eye motion as continuous functions of time (vectorised)."""

    def __init__(self, seeds: np.random.SeedSequence, p: SceneParams, t_end: float) -> None:
        self.p = p
        self._seeds = seeds.spawn(5)
        rng = np.random.default_rng(self._seeds[3])
        self._sac_t, self._sac_d = _saccades(rng, t_end, p.saccade_rate_hz, p.saccade_px)

    def _sig(self, i: int, t: np.ndarray, dims: int, fmin: float, fmax: float) -> np.ndarray:
        # the same seed on every call: any t gives a point of the same curve
        rng = np.random.default_rng(self._seeds[i])
        return _smooth_signal(rng, t, dims, fmin, fmax)

    def zoom(self, t: np.ndarray) -> np.ndarray:
        return 1.0 + self.p.zoom_amplitude * self._sig(0, t, 1, 0.03, 0.12)[:, 0]

    def pan(self, t: np.ndarray) -> np.ndarray:
        return self.p.pan_px * self._sig(1, t, 2, 0.02, 0.1)

    def eye(self, t: np.ndarray) -> np.ndarray:
        drift = self.p.eye_drift_px * self._sig(2, t, 2, 0.05, 0.4)
        for ts, d in zip(self._sac_t, self._sac_d, strict=True):
            tau = np.clip((t - ts) / 0.06, 0.0, 1.0)  # a 60 ms minimum-jerk jump
            drift = drift + d[None] * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)[:, None]
        return drift

    def torsion(self, t: np.ndarray) -> np.ndarray:
        return self.p.torsion_deg * self._sig(4, t, 1, 0.03, 0.2)[:, 0]


# ---------------------------------------------------------------------- frame pieces
def _reflection_sprite(radius: float, strength: float) -> np.ndarray:
    """A specular spot: saturated core, soft halo (uint8 BGR, slightly cool white)."""
    half = math.ceil(radius * 3.2) + 1
    yy, xx = np.mgrid[-half : half + 1, -half : half + 1].astype(np.float32)
    r2 = (xx * xx + yy * yy) / (radius * radius)
    core = np.clip(2.2 * np.exp(-r2 * 1.4), 0, 1)
    halo = 0.28 * np.exp(-r2 / 5.0)
    v = strength * np.clip(core + halo, 0, 1) * 255.0
    return np.clip(np.dstack([v, v * 0.98, v * 0.94]), 0, 255).astype(np.uint8)


def _add_sprite(frame: np.ndarray, sprite: np.ndarray, cx: float, cy: float) -> None:
    import cv2

    h, w = frame.shape[:2]
    sh, sw = sprite.shape[:2]
    x0, y0 = round(cx) - sw // 2, round(cy) - sh // 2
    fx0, fy0, fx1, fy1 = max(x0, 0), max(y0, 0), min(x0 + sw, w), min(y0 + sh, h)
    if fx1 <= fx0 or fy1 <= fy0:
        return
    roi = frame[fy0:fy1, fx0:fx1]
    spr = sprite[fy0 - y0 : fy1 - y0, fx0 - x0 : fx1 - x0]
    cv2.add(roi, spr, dst=roi)


def _vignette(p: SceneParams, size: tuple[int, int], scale: float) -> np.ndarray:
    """Microscope vignetting over a ``size = (w, h)`` image whose centre is the frame centre
    at zoom 1 (``scale`` image px per frame px); float32 gain 0..1."""
    w, h = size
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    fx = (xx - (w - 1) / 2) / (scale * p.width / 2)
    fy = (yy - (h - 1) / 2) / (scale * p.height / 2)
    r = np.sqrt(fx * fx + fy * fy) / math.sqrt(2)
    return (1.0 - p.vignette * np.clip(r, 0, 1.3) ** 2.2).astype(np.float32)


# ---------------------------------------------------------------------- encoding
@contextlib.contextmanager
def _h264_writer(path: Path, fps: float, p: SceneParams, container_format: str):
    import av

    container = av.open(str(path), "w", format=container_format)
    try:
        rate = Fraction(fps).limit_denominator(1001)
        stream = container.add_stream("libx264", rate=rate)
        stream.width, stream.height = p.width, p.height
        stream.pix_fmt = "yuv420p"
        stream.options = {
            "crf": str(int(p.crf)),
            "preset": p.preset,
            "g": str(max(1, round(p.gop_seconds * fps))),
        }
        stream.codec_context.time_base = 1 / rate

        def write(yuv: np.ndarray, index: int) -> None:
            frame = av.VideoFrame.from_ndarray(yuv, format="yuv420p")
            frame.pts = index
            frame.time_base = 1 / rate
            for packet in stream.encode(frame):
                container.mux(packet)

        yield write
        for packet in stream.encode():
            container.mux(packet)
    finally:
        container.close()


# ---------------------------------------------------------------------- main
def render_video(
    out_path: str | os.PathLike[str],
    seconds: float = 10.0,
    seed: int = 0,
    fps: float = 25.0,
    skill: float = 0.5,
    *,
    trajectory: Trajectory | None = None,
    params: SceneParams | None = None,
    tool_style: ToolStyle | None = None,
    progress: ProgressCallback | None = None,
    overwrite: bool = False,
) -> RenderResult:
    """Render a synthetic capsulorhexis microscope video with ground-truth boxes.

    The five outputs (:func:`video_output_paths`) are checked before any frame is rendered
    (:func:`check_video_outputs`): files of an earlier render of this same video are
    replaced, any other existing file only with ``overwrite``. Every output is first
    written to a temporary folder beside the video; only when all are complete are the old
    files moved aside and the new ones renamed into place, and if one of those renames
    fails the old files are put back. So an error or an interrupt (Ctrl-C) leaves either
    all the old files or all the new ones, never a new video beside an old sidecar. Not
    guaranteed: a power cut or ``kill -9`` during the final renames (a few system calls)
    can leave a mix, and a hidden ``.<name>.render-*.tmp`` folder.

    Parameters
    ----------
    out_path : str or Path
        The video file (``.mp4``; ``.mov`` and ``.mkv`` also work). Its folder is created.
    seconds : float
        Length of the video.
    seed : int
        Seed of everything: the trial (``generate_trial(skill, seed, rate=fps)``) and the scene.
    fps : float
        Frame rate (the paper's microscope: 25-30).
    skill : float
        Surgeon skill of the synthetic trial, 0 (novice) .. 1 (expert).
    trajectory : Trajectory, optional
        A tip path to render instead of a generated trial: mm, channels ``x, y`` relative
        to the pupil centre (image axes); resampled to ``fps``; meta ``pupil_diameter_mm``
        (default 7.5).
    params : SceneParams, optional
        Scene, camera and encoder parameters.
    tool_style : ToolStyle, optional
        Shape and look of the instrument (:class:`surgpath.tracking.render_tool.ToolStyle`).
    progress : callable, optional
        ``progress(done, total, message)`` after each frame.
    overwrite : bool
        Replace existing files at the output paths that are not this video's earlier render.

    Returns
    -------
    RenderResult
        Paths of the video, ``<stem>.truth.csv``, ``<stem>.trajectory.csv``, ``<stem>.json``;
        the trajectory rendered; the truth table.

    Raises
    ------
    SurgpathInputError
        Bad parameters (a negative seed among them) or output path, or an output that
        exists and is not this video's (without ``overwrite``).

    Examples
    --------
    >>> res = render_video("clip.mp4", seconds=4, seed=1)  # doctest: +SKIP
    >>> res.truth_path.name  # doctest: +SKIP
    'clip.truth.csv'
    """
    import cv2

    from surgpath.tracking.render_eye import make_eye_texture
    from surgpath.tracking.render_tool import draw_tool, tool_pose

    t_start = time.perf_counter()
    p = params or SceneParams()
    out = Path(out_path)
    container_format = _container_format(out)
    if not (math.isfinite(fps) and 5.0 <= fps <= 120.0):
        raise SurgpathInputError(f"fps must be between 5 and 120, got {fps}")
    if not (math.isfinite(seconds) and 0 < seconds <= 3600):
        raise SurgpathInputError(f"seconds must be in (0, 3600], got {seconds}")
    if not 0.0 <= skill <= 1.0:
        raise SurgpathInputError(f"skill must be between 0 and 1, got {skill}")
    if p.width % 2 or p.height % 2 or p.width < 64 or p.height < 64:
        raise SurgpathInputError(f"frame size must be even and >= 64, got {p.width}x{p.height}")
    from surgpath.data.synthetic import check_seed

    seed = check_seed(seed)
    n = max(1, round(seconds * fps))
    check_video_outputs(out, overwrite=overwrite)

    # --- the tip path
    if trajectory is None:
        trial = _trial_trajectory(skill, seed, fps)
        source = "surgpath.data.synthetic.generate_trial"
    else:
        trial = trajectory
        source = "given"
    tip_mm, fitted = _fit_trajectory(trial, n, fps)
    pupil_mm = float(trial.meta.get("pupil_diameter_mm", 7.5))
    if not 2.0 <= pupil_mm <= 10.0:
        raise SurgpathInputError(f"pupil_diameter_mm must be 2-10 mm, got {pupil_mm}")
    incision_deg = float(trial.meta.get("incision_deg", 0.0))

    # --- randomness: one root, independent streams per part
    root = np.random.SeedSequence([int(seed), 0x5E71DE0])
    ss_tex, ss_motion, ss_refl, ss_noise, ss_glint = root.spawn(5)
    rng_tex = np.random.default_rng(ss_tex)
    rng_refl = np.random.default_rng(ss_refl)
    rng_noise = np.random.default_rng(ss_noise)
    rng_glint = np.random.default_rng(ss_glint)

    # --- the static eye texture, at a finer scale than the frame
    tex_scale = 1.25  # texture px per frame px at zoom 1
    rp_frame = p.pupil_diameter_px / 2.0
    zmin = 1.0 - p.zoom_amplitude
    margin = p.pan_px + p.eye_drift_px + 4 * p.saccade_px + 20
    half_w = (p.width / 2 + margin) / zmin * 1.05
    half_h = (p.height / 2 + margin) / zmin * 1.05
    tex_w = int(2 * math.ceil(half_w * tex_scale / 2) * 2)
    tex_h = int(2 * math.ceil(half_h * tex_scale / 2) * 2)
    limbus_ratio = CORNEA_DIAMETER_MM / pupil_mm
    eye = make_eye_texture((tex_w, tex_h), rp_frame * tex_scale, limbus_ratio, rng_tex)
    tcx, tcy = eye.center
    # vignetting is fixed to the camera, but smooth: the eye moves a few percent of its
    # scale, so it is baked into the texture (one multiply per video, not per frame)
    gain = _vignette(p, (tex_w, tex_h), tex_scale)[..., None]
    texture = np.clip(eye.image.astype(np.float32) * gain, 0, 255).astype(np.uint8)

    # --- motion of every frame, and at the sub-exposure times (motion blur)
    style = tool_style or ToolStyle()
    motion = _Motion(ss_motion, p, n / fps + 1.0)
    times = np.arange(n) / fps
    frame_c = np.array([(p.width - 1) / 2.0, (p.height - 1) / 2.0])

    def state(t: np.ndarray, tip: np.ndarray) -> dict[str, np.ndarray]:
        z = motion.zoom(t)
        c = frame_c[None] + motion.pan(t) + motion.eye(t)
        rot = motion.torsion(t)
        ppm = z * p.pupil_diameter_px / pupil_mm
        inc_ang = math.radians(incision_deg) + np.radians(rot)
        inc_r = 0.94 * z * rp_frame * limbus_ratio
        inc = c + inc_r[:, None] * np.column_stack([np.cos(inc_ang), np.sin(inc_ang)])
        return {
            "zoom": z,
            "centre": c,
            "rot": rot,
            "ppm": ppm,
            "tip": c + tip * ppm[:, None],
            "incision": inc,
        }

    st = state(times, tip_mm)
    # tip path between frames, for the exposure (linear in mm between samples)
    frame_pos = np.arange(n, dtype=np.float64)

    def tip_at(fr: np.ndarray) -> np.ndarray:
        fr = np.clip(fr, 0, n - 1)
        return np.column_stack([np.interp(fr, frame_pos, tip_mm[:, k]) for k in range(2)])

    # --- truth table
    r_px = st["zoom"] * rp_frame
    tb = float(p.tool_box_px)
    truth = np.column_stack(
        [
            frame_pos,
            st["centre"][:, 0] - r_px,
            st["centre"][:, 1] - r_px,
            2 * r_px,
            2 * r_px,
            st["tip"][:, 0] - tb / 2,
            st["tip"][:, 1] - tb / 2,
            np.full(n, tb),
            np.full(n, tb),
            st["tip"][:, 0],
            st["tip"][:, 1],
        ]
    )

    # --- reflections: Purkinje images of the microscope lamp, near the corneal apex; they
    # follow the eye only partly (the lamp is fixed to the microscope)
    # None starts inside the frame-0 tool box (trackers are initialised there); the tip
    # passes over them later.
    tip0 = tip_mm[0] / (pupil_mm / 2.0)  # in pupil radii
    refl_base = []
    for k in range(p.n_reflections):
        for attempt in range(200):
            if k == 0:  # the main one, near the centre
                rr, rad, strength = 0.18, 9.0, 1.0
            else:  # others further out, one on the rhexis ring where the tip passes
                rr = rng_refl.uniform(0.55, 0.85) if k == 1 else rng_refl.uniform(0.25, 0.6)
                rad, strength = rng_refl.uniform(4.5, 7.5), rng_refl.uniform(0.8, 1.0)
            rr = min(0.9, rr + 0.01 * max(0, attempt - 20))  # crowded: move outwards
            ang = rng_refl.uniform(0, 2 * math.pi)
            ox, oy = rr * math.cos(ang), rr * math.sin(ang)
            clear = (p.tool_box_px * 0.75 + 3.2 * rad + 6.0) / rp_frame
            if math.hypot(ox - tip0[0], oy - tip0[1]) > clear:
                break
        refl_base.append((ox, oy, rad, strength))
    refl_wobble = _smooth_signal(rng_refl, times, 2 * max(1, p.n_reflections), 0.05, 0.5)
    glint = np.clip(0.5 + 0.6 * _smooth_signal(rng_glint, times, 1, 0.2, 1.2)[:, 0], 0, 1)
    sprites: dict[tuple[int, int], np.ndarray] = {}

    # --- per-frame constant pieces
    flick = 1.0 + p.flicker * _smooth_signal(rng_noise, times, 1, 0.5, 4.0)[:, 0]
    n_bank = 8
    noise_bank = [  # sensor noise, on the luma plane
        np.round(rng_noise.normal(0.0, p.noise_sd, (p.height, p.width))).astype(np.int16)
        for _ in range(n_bank)
    ]
    noise_pick = rng_noise.integers(0, n_bank, n)
    eye_all = motion.eye(times)
    mean_eye = eye_all.mean(axis=0)

    # every output goes to a staging folder beside the video, renamed into place at the end
    paths = video_output_paths(out)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.render-", suffix=".tmp", dir=_parent(out)))
    try:
        tmp = stage / out.name
        with _h264_writer(tmp, fps, p, container_format) as write:
            for i in range(n):
                z = float(st["zoom"][i])
                c = st["centre"][i]
                rot = math.radians(float(st["rot"][i]))
                s = z / tex_scale
                a, b = s * math.cos(rot), s * math.sin(rot)
                m = np.array(
                    [[a, -b, c[0] - (a * tcx - b * tcy)], [b, a, c[1] - (b * tcx + a * tcy)]]
                )
                frame = cv2.warpAffine(
                    texture,
                    m,
                    (p.width, p.height),
                    flags=cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REFLECT_101,
                )
                # instrument, with motion blur over the exposure
                speed = float(
                    np.hypot(*(tip_at(np.array([i + 0.5])) - tip_at(np.array([i - 0.5])))[0])
                )
                blur_px = speed * float(st["ppm"][i]) * style.exposure
                k_sub = int(np.clip(math.ceil(blur_px / 1.5), 1, 8))
                if k_sub == 1:
                    sub = np.array([float(i)])
                else:
                    sub = i + style.exposure * (np.linspace(-0.5, 0.5, k_sub))
                sub_tip = c[None] + tip_at(sub) * float(st["ppm"][i])
                poses = [
                    tool_pose(sub_tip[j], st["incision"][i], float(st["ppm"][i]), style)
                    for j in range(len(sub))
                ]
                if p.draw_tool:
                    draw_tool(frame, poses, style, z, float(glint[i]))
                # corneal reflections over everything (they are on the cornea's surface)
                eye_off = eye_all[i] - mean_eye
                for k, (ox, oy, rad, strength) in enumerate(refl_base):
                    wob = refl_wobble[i, 2 * k : 2 * k + 2] * 0.03
                    cx = c[0] + z * rp_frame * (ox + wob[0]) - 0.5 * eye_off[0]
                    cy = c[1] + z * rp_frame * (oy + wob[1]) - 0.5 * eye_off[1]
                    key = (round(rad * z * 4), round(strength * 20))
                    if key not in sprites:
                        sprites[key] = _reflection_sprite(key[0] / 4.0, key[1] / 20.0)
                    _add_sprite(frame, sprites[key], cx, cy)
                # illumination flicker and sensor noise, on the luma plane
                yuv = cv2.cvtColor(frame, cv2.COLOR_BGR2YUV_I420)  # BT.601 limited, as x264
                yuv[: p.height] = cv2.addWeighted(
                    yuv[: p.height],
                    float(flick[i]),
                    noise_bank[noise_pick[i]],
                    1.0,
                    0.0,
                    dtype=cv2.CV_8U,
                )
                write(yuv, i)
                report(progress, i + 1, n, "rendering")
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # a video is an ordinary file
        video_sha256 = sha256_file(tmp)

        # --- the files beside the video
        truth_path = paths["truth"]
        atomic_write_text(stage / truth_path.name, _truth_csv_text(truth))
        traj_meta = {k: v for k, v in trial.meta.items() if k != "path"}
        rendered = Trajectory(
            tip_mm,
            ("x", "y"),
            rate=fps,
            units="mm",
            meta={
                **traj_meta,
                "pupil_diameter_mm": pupil_mm,
                "video": out.name,
                "trajectory_source": source,
                "trajectory_fitted": fitted,
            },
        )
        traj_path = paths["trajectory"]
        write_trajectory(rendered, stage / traj_path.name)
        sidecar = paths["sidecar"]
        elapsed = time.perf_counter() - t_start
        atomic_write_json(
            stage / sidecar.name,
            {
                "format": SIDECAR_FORMAT,
                "version": SIDECAR_VERSION,
                "seed": int(seed),
                "seconds": float(seconds),
                "fps": float(fps),
                "skill": float(skill),
                "n_frames": n,
                "codec": "h264",
                "pix_fmt": "yuv420p",
                "scene": asdict(p),
                "tool": asdict(style),
                "iris_palette": eye.palette,
                "pupil_diameter_mm": pupil_mm,
                "px_per_mm_at_zoom_1": p.pupil_diameter_px / pupil_mm,
                "incision_deg": incision_deg,
                "reflections": [
                    {"offset_pupil_radii": [ox, oy], "radius_px": rad, "strength": s_}
                    for ox, oy, rad, s_ in refl_base
                ],
                "truth_definition": {
                    "columns": list(TRUTH_COLUMNS),
                    "pupil": (
                        "bounding box of the circular pupil (top-left x, y, width, height), px"
                    ),
                    "tool": f"{p.tool_box_px} x {p.tool_box_px} px square centred on the tip",
                    "tip": "the sharp end of the instrument, px",
                },
                "trajectory": {
                    "source": source,
                    "fitted": fitted,
                    "trial_id": trial.meta.get("trial_id"),
                    "label": trial.meta.get("label"),
                    "units": "mm",
                    "axes": "x right, y down, relative to the pupil centre",
                },
                "files": {
                    "video": out.name,
                    "truth": truth_path.name,
                    "trajectory": traj_path.name,
                },
                "video_sha256": video_sha256,
                "render_seconds": elapsed,
                "versions": library_versions(),
            },
        )
        # --- all complete: replace the old files together (or leave them all)
        _replace_together([(stage / dest.name, dest) for dest in paths.values()], stage)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return RenderResult(
        video_path=out,
        truth_path=truth_path,
        trajectory=rendered,
        trajectory_path=traj_path,
        sidecar_path=sidecar,
        n_frames=n,
        fps=float(fps),
        seconds_elapsed=elapsed,
        truth=truth,
    )


def _parent(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    return path.parent


def _truth_csv_text(truth: np.ndarray) -> str:
    buf = io.StringIO()
    buf.write(",".join(TRUTH_COLUMNS) + "\n")
    for row in truth:
        buf.write(str(int(row[0])))
        for v in row[1:]:
            buf.write(f",{v:.3f}")
        buf.write("\n")
    return buf.getvalue()


def read_truth(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a ground-truth CSV (:data:`TRUTH_COLUMNS`) into an ``(n_frames, 11)`` array.

    The same reader as ``track-eval`` (:func:`surgpath.tracking.evaluate.read_truth`), as one
    array in :data:`TRUTH_COLUMNS` order.

    Parameters
    ----------
    path : str or PathLike
        A ``<stem>.truth.csv`` as :func:`render_video` writes it.

    Returns
    -------
    ndarray, shape (n_frames, 11)

    Raises
    ------
    SurgpathInputError
        Missing file, wrong header, a bad number, frames not 0, 1, 2, ..., a box of zero or
        negative size (naming the line).
    """
    from surgpath.tracking.evaluate import read_truth as read_truth_boxes

    truth = read_truth_boxes(path)
    return np.column_stack([truth.frames, truth.pupil, truth.tool, truth.tip]).astype(np.float64)
