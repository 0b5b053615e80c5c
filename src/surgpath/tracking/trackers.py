"""One interface over OpenCV's box trackers (and the dedicated pupil locator).

Every tracker made by :func:`create_tracker` has ``init(frame, box)`` and
``update(frame) -> (ok, box)``, with boxes as float ``(x, y, w, h)`` in full-frame pixels.
A tracker can work on a downscaled frame (``scale``) for speed; boxes stay in full-frame
coordinates. The list of trackers is built from what the installed ``cv2`` offers
(``hasattr``), since OpenCV 4.x and 5.x, contrib or not, differ.

Lost targets are recognised by :class:`LostDetector`: the tracker reports failure, the box
leaves the frame, it jumps or changes size suddenly, or the frame holds no image. Its one
size in pixels (:attr:`LostParams.min_jump_px`) is that of a 720x576 video and follows the frame's
:func:`~surgpath.tracking.scale.frame_scale`, as the tip locator's sizes do.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Protocol

import cv2
import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.tracking.image_motion import image_shift
from surgpath.tracking.scale import frame_scale

Box = tuple[float, float, float, float]

#: Tracker used for the tool when none is named: the tool-tip locator
#: (:mod:`surgpath.tracking.tooltip`). Chosen by ``track-eval`` over 5 seeded synthetic
#: videos (``benchmarks/bench_tracking_accuracy.py``, table in
#: ``benchmarks/results/tracking.md``): mean tip error 1.91 px, 99.9 % of frames within
#: 20 px, trajectory correlation >= 0.993 on every video; ``csrt+tip`` is as accurate
#: (1.91 px) but 6x slower, CSRT alone 3.09 px, KCF 2.26 px.
DEFAULT_TOOL_TRACKER = "tip"
#: Tracker used for the pupil when none is named (the dedicated locator, same benchmark).
DEFAULT_PUPIL_TRACKER = "pupil"


@dataclass(frozen=True)
class TrackerInfo:
    """What is known about one tracker kind.

    Parameters
    ----------
    name : str
        Name used by :func:`create_tracker` (lower case).
    factory : str
        Dotted ``cv2`` attribute path of the factory (``""`` for surgpath's own).
    deterministic : bool
        Whether two runs on the same video give the same boxes.
    model_files : tuple of str
        Parameter names that must point to model files (DNN trackers).
    description : str
        One line for ``--help``.
    """

    name: str
    factory: str
    deterministic: bool
    model_files: tuple[str, ...]
    description: str


_KNOWN = (
    TrackerInfo("csrt", "TrackerCSRT_create", True, (), "discriminative correlation filter"),
    TrackerInfo("kcf", "TrackerKCF_create", True, (), "kernelised correlation filter (fast)"),
    TrackerInfo("mil", "TrackerMIL_create", False, (), "multiple instance learning (slow)"),
    TrackerInfo("mosse", "legacy.TrackerMOSSE_create", True, (), "MOSSE correlation filter"),
    TrackerInfo("medianflow", "legacy.TrackerMedianFlow_create", True, (), "median flow"),
    TrackerInfo("boosting", "legacy.TrackerBoosting_create", True, (), "online boosting (slow)"),
    TrackerInfo("tld", "legacy.TrackerTLD_create", False, (), "tracking-learning-detection"),
    TrackerInfo("vit", "TrackerVit_create", True, ("net",), "ViT tracker (needs net=ONNX)"),
    TrackerInfo(
        "nano",
        "TrackerNano_create",
        True,
        ("backbone", "neckhead"),
        "NanoTrack (needs backbone= and neckhead= ONNX)",
    ),
    TrackerInfo(
        "dasiamrpn",
        "TrackerDaSiamRPN_create",
        True,
        ("model", "kernel_cls1", "kernel_r1"),
        "DaSiamRPN (needs model=, kernel_cls1=, kernel_r1= ONNX)",
    ),
)
_PUPIL = TrackerInfo("pupil", "", True, (), "dedicated pupil locator (ellipse fit on the reflex)")
_TIP = TrackerInfo("tip", "", True, (), "dedicated tool-tip locator (distal end of the metal)")
_CSRT_TIP = TrackerInfo(
    "csrt+tip", "TrackerCSRT_create", True, (), "CSRT re-anchored by the tool-tip locator"
)
_OWN = {info.name: info for info in (_PUPIL, _TIP, _CSRT_TIP)}


class BoxTracker(Protocol):
    """What every tracker offers."""

    def init(self, frame: np.ndarray, box: Box) -> None:
        """Start tracking ``box`` in ``frame``.

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3), uint8
            BGR frame.
        box : (x, y, w, h)
            The target's box in full-frame pixels.
        """

    def update(self, frame: np.ndarray) -> tuple[bool, Box]:
        """Find the target in the next frame; ``(ok, box)``.

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3), uint8
            The next BGR frame.

        Returns
        -------
        ok : bool
            Whether the tracker found the target.
        box : (x, y, w, h)
            Its answer in full-frame pixels.
        """


def _resolve(path: str) -> Callable[..., Any] | None:
    obj: Any = cv2
    for part in path.split("."):
        if not hasattr(obj, part):
            return None
        obj = getattr(obj, part)
    return obj


def tracker_info(name: str) -> TrackerInfo:
    """The :class:`TrackerInfo` of a tracker name (case-insensitive).

    Parameters
    ----------
    name : str
        Tracker name; surrounding spaces are ignored.

    Returns
    -------
    TrackerInfo

    Raises
    ------
    SurgpathInputError
        An unknown name (the message lists the available trackers).
    """
    key = name.strip().lower()
    if key in _OWN:
        return _OWN[key]
    for info in _KNOWN:
        if info.name == key:
            return info
    model = [i.name for i in _KNOWN if i.model_files and _resolve(i.factory) is not None]
    also = f" (and, given model files through the library: {', '.join(model)})" if model else ""
    raise SurgpathInputError(
        f"unknown tracker {name!r}; available: {', '.join(available_trackers())}{also}"
    )


def available_trackers(include_model_trackers: bool = False) -> list[str]:
    """Tracker names this installation can create.

    Parameters
    ----------
    include_model_trackers : bool
        Also list the DNN trackers (``vit``, ``nano``, ``dasiamrpn``) that need model files
        no wheel ships; they work only when the user gives the files.

    Returns
    -------
    list of str
        E.g. ``["csrt", "kcf", "mil", "mosse", "medianflow", "boosting", "tld", "pupil",
        "tip", "csrt+tip"]``.
    """
    out = []
    for info in _KNOWN:
        if info.model_files and not include_model_trackers:
            continue
        if _resolve(info.factory) is not None:
            out.append(info.name)
    out.append(_PUPIL.name)
    out.append(_TIP.name)
    if _resolve(_CSRT_TIP.factory) is not None:
        out.append(_CSRT_TIP.name)
    return out


def _params_factory(factory: str) -> Callable[[], Any] | None:
    if factory.startswith("legacy."):
        return None
    return _resolve(factory.replace("_create", "_Params"))


def _make_cv2_tracker(info: TrackerInfo, options: dict[str, Any]) -> Any:
    factory = _resolve(info.factory)
    if factory is None:
        raise SurgpathInputError(f"tracker {info.name!r} is not offered by this OpenCV build")
    missing = [m for m in info.model_files if m not in options]
    if missing:
        raise SurgpathInputError(
            f"tracker {info.name!r} needs model files: give {', '.join(missing)}=PATH"
        )
    for m in info.model_files:
        if not Path(options[m]).is_file():
            raise SurgpathInputError(f"model file for {m!r} not found", path=options[m])
    if not options:
        return factory()
    pf = _params_factory(info.factory)
    if pf is None:
        raise SurgpathInputError(f"tracker {info.name!r} takes no options, got {sorted(options)}")
    params = pf()
    for key, value in options.items():
        if not hasattr(params, key):
            valid = sorted(a for a in dir(params) if not a.startswith("_"))
            raise SurgpathInputError(
                f"tracker {info.name!r} has no option {key!r}; options: {', '.join(valid)}"
            )
        current = getattr(params, key)
        try:
            setattr(params, key, type(current)(value) if current is not None else value)
        except (TypeError, ValueError, cv2.error) as err:
            raise SurgpathInputError(f"tracker option {key}={value!r}: {err}") from None
    try:
        return factory(params)
    except cv2.error as err:
        raise SurgpathInputError(f"cannot create tracker {info.name!r}: {err}") from None


def _int_box(box: Box) -> tuple[int, int, int, int]:
    x, y, w, h = box
    return (round(x), round(y), max(1, round(w)), max(1, round(h)))


def resolve_scale(scale: float | str, box: Box, min_side: float = 32.0) -> float:
    """The downscale factor a tracker uses for a box.

    Parameters
    ----------
    scale : float or ``"auto"``
        A factor in (0, 1], or ``"auto"``: the largest reduction that keeps the box's smaller
        side at least ``min_side`` pixels (never enlarging).
    box : (x, y, w, h)
        The initial box.
    min_side : float
        Smallest side in pixels kept by ``"auto"``.

    Returns
    -------
    float
        Factor in (0, 1].
    """
    if isinstance(scale, str):
        if scale != "auto":
            raise SurgpathInputError(f"scale must be a number in (0, 1] or 'auto', got {scale!r}")
        side = min(box[2], box[3])
        return float(min(1.0, max(0.125, min_side / side))) if side > 0 else 1.0
    s = float(scale)
    if not (0 < s <= 1) or not math.isfinite(s):
        raise SurgpathInputError(f"scale must be in (0, 1], got {scale}")
    return s


#: The smallest move of the eye in one frame (px at 720x576, scaled by
#: :func:`~surgpath.tracking.scale.frame_scale`) for which a box tracker re-starts where the
#: eye took the target (:meth:`OpenCVTracker.follow`): half of what
#: :meth:`~surgpath.tracking.tooltip.TipLocator.follow` takes (20 px), since MOSSE already
#: lost the tool after a 20 px jump (``benchmarks/results/tracking.md``).
FOLLOW_MIN_PX = 10.0


class OpenCVTracker:
    """An OpenCV tracker behind the common interface, optionally on a downscaled frame.

    Parameters
    ----------
    name : str
        A name from :func:`available_trackers`.
    scale : float or ``"auto"``
        Downscale factor of the frames the tracker sees (see :func:`resolve_scale`).
    min_side : float
        Smallest box side kept by ``scale="auto"``.
    follow_eye : bool
        Re-start where a jump of the eye took the target (:meth:`follow`). False: the
        tracker before session 22, which kept looking where the target had been.
    **options
        OpenCV tracker parameters (e.g. ``use_segmentation=False`` for CSRT, ``net=PATH``
        for Vit).
    """

    def __init__(
        self,
        name: str,
        scale: float | str = 1.0,
        min_side: float = 32.0,
        follow_eye: bool = True,
        **options: Any,
    ) -> None:
        self.info = tracker_info(name)
        self.name = self.info.name
        self.options = dict(options)
        self.scale_option = scale
        self.min_side = float(min_side)
        if not isinstance(follow_eye, bool):
            raise SurgpathInputError(f"follow_eye must be true or false, got {follow_eye!r}")
        self.follow_eye = follow_eye
        self.scale = 1.0
        self._tracker: Any = None
        self._residual = (0.0, 0.0)
        self._last: np.ndarray | None = None  # the last frame seen (follow_eye only)
        self._box: Box | None = None  # the last box given or found
        self._jump: tuple[float, float] | None = None  # the eye's jump, from follow()
        # fail early on bad options or missing model files
        _make_cv2_tracker(self.info, self.options)

    def _keep(self, frame: np.ndarray, box: Box | None) -> None:
        """Remember the frame (a copy: callers reuse their buffers) and a found box."""
        if self.follow_eye:
            self._last = frame.copy()
        if box is not None:
            self._box = box

    def follow(self, shift: tuple[float, float]) -> bool:
        """Re-start where a jump of the eye took the target.

        The whole image moved by ``shift`` (the pupil's move): a box tracker searches near
        its last box only, so after a jump of more than its search window it kept finding
        something where the target had been (CSRT on the benchmark's 60 px jump: no frame
        lost and the box 95 px from the tip for the rest of the video). A move of at least
        :data:`FOLLOW_MIN_PX` (scaled to the frame) marks a jump: the next :meth:`update`
        measures the image's move and starts the tracker again on the last frame it saw,
        moved by that, at its last box moved alike (:meth:`_restart_after_jump`), and then
        tracks the target's own motion into the new frame as before the jump.

        Parameters
        ----------
        shift : (dx, dy)
            The eye's move since the last frame, full-frame pixels.

        Returns
        -------
        bool
            Whether the tracker was moved (False: a small or non-finite shift, before
            :meth:`init`, or ``follow_eye`` off).
        """
        d = np.asarray(shift, dtype=np.float64)
        if not self.follow_eye or self._last is None or self._box is None:
            return False
        if not np.all(np.isfinite(d)) or float(np.hypot(*d)) < FOLLOW_MIN_PX * frame_scale(
            self._last.shape
        ):
            return False
        self._jump = (float(d[0]), float(d[1]))
        return True

    def _restart_after_jump(self, frame: np.ndarray) -> Box | None:
        """Start again on the last frame moved by the image's jump into ``frame``; the box
        started on (None: no jump, nothing done).

        The jump is measured on the two frames (phase correlation of the grey images at
        half size, :func:`image_shift`); where that finds no clear peak the pupil's move
        given to :meth:`follow` is used. The pupil's move alone is short of a large jump by
        up to a third (the pupil locator takes a frame or two to catch up: 65 px in the
        first frame of a 90 px jump), and its catching up is no jump of the image: where
        the frames show a move under :data:`FOLLOW_MIN_PX` the tracker goes on as it was
        (a start in every frame would leave the box behind the target's own motion). The
        shift is rounded to whole pixels, so the frame started on is not blurred by
        interpolation (MOSSE then lost the tool on one more of the benchmark's three
        videos).
        """
        assert self._last is not None and self._box is not None and self._jump is not None
        d = image_shift(self._last, frame)
        dx, dy = (float(round(v)) for v in (self._jump if d is None else d))
        self._jump = None
        if d is not None and math.hypot(dx, dy) < FOLLOW_MIN_PX * frame_scale(frame.shape):
            return None  # the image did not jump: the pupil's estimate catching up after one
        h, w = self._last.shape[:2]
        moved = cv2.warpAffine(
            self._last,
            np.float32([[1, 0, dx], [0, 1, dy]]),
            (w, h),
            borderMode=cv2.BORDER_REPLICATE,
        )
        x, y, bw, bh = self._box
        box = (x + dx, y + dy, bw, bh)
        self.init(moved, box)
        return box

    def _prepare(self, frame: np.ndarray) -> np.ndarray:
        if self.scale == 1.0:
            return frame
        return cv2.resize(frame, None, fx=self.scale, fy=self.scale, interpolation=cv2.INTER_AREA)

    def init(self, frame: np.ndarray, box: Box) -> None:
        """Start tracking ``box`` (full-frame pixels) in ``frame``.

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3), uint8
            BGR frame.
        box : (x, y, w, h)
            The target's box; the scale is resolved from it (:func:`resolve_scale`).

        Raises
        ------
        SurgpathInputError
            A bad scale, or OpenCV could not start the tracker.
        """
        self.scale = resolve_scale(self.scale_option, box, self.min_side)
        self._tracker = _make_cv2_tracker(self.info, self.options)
        s = self.scale
        # pixel centres at integer coordinates: resizing by s maps x to (x + 0.5) * s - 0.5
        exact = ((box[0] + 0.5) * s - 0.5, (box[1] + 0.5) * s - 0.5, box[2] * s, box[3] * s)
        small = _int_box(exact)
        # OpenCV takes an integer box: carry the rounding residual of the centre
        self._residual = (
            exact[0] + exact[2] / 2 - (small[0] + small[2] / 2),
            exact[1] + exact[3] / 2 - (small[1] + small[3] / 2),
        )
        try:
            self._tracker.init(self._prepare(frame), small)
        except cv2.error as err:
            raise SurgpathInputError(f"tracker {self.name!r} could not start: {err}") from None
        self._keep(frame, tuple(float(v) for v in box))  # type: ignore[arg-type]

    def update(self, frame: np.ndarray) -> tuple[bool, Box]:
        """Track into ``frame``; ``(ok, box)`` with the box in full-frame pixels.

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3), uint8
            The next BGR frame.

        Returns
        -------
        ok : bool
            False also when OpenCV raised (the box is then all NaN).
        box : (x, y, w, h)

        Raises
        ------
        RuntimeError
            :meth:`init` was not called first.
        """
        if self._tracker is None:
            raise RuntimeError("init() must be called before update()")
        restarted = self._restart_after_jump(frame) if self._jump is not None else None
        try:
            ok, b = self._tracker.update(self._prepare(frame))
            if not ok and restarted is not None:
                # the moved last frame did not lead into this one (MOSSE on one benchmark
                # video): start on this frame itself, the target's own motion since unknown
                self.init(frame, restarted)
                ok, b = self._tracker.update(self._prepare(frame))
        except cv2.error:
            return False, (math.nan, math.nan, math.nan, math.nan)
        s = self.scale
        cx = b[0] + b[2] / 2 + self._residual[0]
        cy = b[1] + b[3] / 2 + self._residual[1]
        w, h = b[2] / s, b[3] / s
        box = ((cx + 0.5) / s - 0.5 - w / 2, (cy + 0.5) / s - 0.5 - h / 2, w, h)
        found: Box = tuple(float(v) for v in box)  # type: ignore[assignment]
        self._keep(frame, found if ok and all(math.isfinite(v) for v in found) else None)
        return bool(ok), found


def create_tracker(name: str, **options: Any) -> BoxTracker:
    """Make a tracker by name.

    Parameters
    ----------
    name : str
        One of :func:`available_trackers` (``csrt``, ``kcf``, ``mosse``, ... or ``pupil``,
        the dedicated pupil locator of :mod:`surgpath.tracking.pupil`, ``tip``, the
        tool-tip locator of :mod:`surgpath.tracking.tooltip`, or ``csrt+tip``, CSRT
        re-anchored by that locator).
    **options
        For the OpenCV trackers: ``scale`` (float in (0, 1] or ``"auto"``), ``min_side``
        and ``*_Params`` fields (model file paths for the DNN ones). For ``pupil``:
        :class:`surgpath.tracking.pupil.PupilParams` fields. For ``tip``:
        :class:`surgpath.tracking.tooltip.TipParams` fields; for ``csrt+tip`` those and
        the CSRT options.

    Returns
    -------
    BoxTracker
        Object with ``init(frame, box)`` and ``update(frame) -> (ok, box)``.

    Examples
    --------
    >>> t = create_tracker("csrt", use_segmentation=False)
    >>> hasattr(t, "init") and hasattr(t, "update")
    True
    """
    info = tracker_info(name)
    if info.name == _PUPIL.name:
        from surgpath.tracking.pupil import PupilLocator, PupilParams

        return PupilLocator(PupilParams.from_dict(options))
    if info.name == _TIP.name:
        from surgpath.tracking.tooltip import TipLocator, TipParams

        return TipLocator(TipParams.from_dict(options))
    if info.name == _CSRT_TIP.name:
        from surgpath.tracking.tooltip import CsrtTipTracker, split_options

        params, csrt_options = split_options(options)
        return CsrtTipTracker(params, **csrt_options)
    return OpenCVTracker(info.name, **options)


#: The dedicated locators follow one kind of target only (a box tracker follows either).
TARGET_ONLY = {_PUPIL.name: "pupil", _TIP.name: "tool", _CSRT_TIP.name: "tool"}
_WHY_NOT = {
    "pupil": "the pupil locator fits an ellipse to the red pupil disc and loses an instrument",
    "tool": "the tip locator looks for the sharp end of an instrument, not for the pupil",
}


def trackers_for_target(target: str, include_model_trackers: bool = False) -> list[str]:
    """The trackers of :func:`available_trackers` that can follow ``target``.

    Parameters
    ----------
    target : {"pupil", "tool"}
        The target; other names (a session's own targets) get every box tracker.
    include_model_trackers : bool
        Also list the DNN trackers that need model files.

    Returns
    -------
    list of str
        The pupil locator only for ``pupil``, ``tip`` and ``csrt+tip`` only for ``tool``;
        the pupil's own locator first, the tool's first.

    Examples
    --------
    >>> "pupil" in trackers_for_target("tool") or "tip" in trackers_for_target("pupil")
    False
    """
    names = [
        n
        for n in available_trackers(include_model_trackers)
        if TARGET_ONLY.get(n, target) == target
    ]
    own = [n for n in names if n in TARGET_ONLY]
    return own + [n for n in names if n not in TARGET_ONLY]


def check_tracker_for_target(target: str, name: str, allow_model_files: bool = True) -> str:
    """Refuse a tracker that cannot follow ``target`` (or needs files the caller cannot give).

    Parameters
    ----------
    target : str
        ``pupil`` or ``tool`` (another name is checked only for model files).
    name : str
        Tracker name (case-insensitive).
    allow_model_files : bool
        False where the caller cannot pass model file paths (the command line): the DNN
        trackers are refused then.

    Returns
    -------
    str
        The canonical tracker name.

    Raises
    ------
    SurgpathInputError
        An unknown tracker, the pupil locator on the tool, the tip locator (or ``csrt+tip``)
        on the pupil, or a tracker that needs model files when they cannot be given; the
        message names the target and lists the trackers that fit it.
    """
    try:
        info = tracker_info(name)
    except SurgpathInputError as err:
        raise SurgpathInputError(f"{target} tracker: {err.message}") from None
    only = TARGET_ONLY.get(info.name)
    if only is not None and target in _WHY_NOT and only != target:
        raise SurgpathInputError(
            f"the {target} tracker cannot be {info.name!r}: {_WHY_NOT[only]}; for the "
            f"{target} use one of {', '.join(trackers_for_target(target))}"
        )
    if info.model_files and not allow_model_files:
        raise SurgpathInputError(
            f"the {target} tracker {info.name!r} needs model files "
            f"({', '.join(info.model_files)}), which only the library can pass "
            f"(create_tracker({info.name!r}, {info.model_files[0]}=PATH)); here use one of "
            f"{', '.join(trackers_for_target(target))}"
        )
    return info.name


def check_session_start(
    session: Any, stop_frame: int | None = None, allow_model_files: bool = False
) -> int:
    """Check, before anything is tracked or saved, that a session can be tracked.

    What :meth:`surgpath.tracking.session.TrackingSession.track` from the first manual
    boxes needs: every target has a manual box; the stop frame lies after the start and
    inside the video; each target's tracker fits it (:func:`check_tracker_for_target`) and
    starts on its first manual box (the frame is read and the tracker initialised there,
    as tracking will: a tool box that is not on the instrument is refused now).

    Parameters
    ----------
    session : TrackingSession
        With its configs and manual boxes set.
    stop_frame : int, optional
        Where tracking will stop (exclusive); default the end of the video.
    allow_model_files : bool
        See :func:`check_tracker_for_target`.

    Returns
    -------
    int
        The start frame (the earliest first manual box).

    Raises
    ------
    SurgpathInputError
        The first problem found, naming the target, its tracker and the frame.
    """
    from surgpath.tracking.session import open_video
    from surgpath.tracking.targets import TargetTracker, validate_box

    firsts = {}
    for t in session.targets:
        manual = session.manual_frames(t)
        if not manual:
            raise SurgpathInputError(f"the session has no manual {t} box to start from")
        firsts[t] = manual[0]
    start = min(firsts.values())
    stop = session.frame_count if stop_frame is None else int(stop_frame)
    if not start < stop <= session.frame_count:
        raise SurgpathInputError(
            f"stop frame {stop} must be after the start frame {start} and at most "
            f"{session.frame_count} (the video's frame count)"
        )
    configs = {t: session.config(t) for t in session.targets}
    for t, cfg in configs.items():
        check_tracker_for_target(t, cfg.tracker, allow_model_files)
    with open_video(session.video_path) as reader:
        for t, f in firsts.items():
            if f >= stop:
                continue  # it joins after the stop: nothing of it is tracked
            cfg = configs[t]
            record = session.record(t, f)
            try:
                # a box the session file holds (edited by hand) must lie inside the frame
                box = validate_box(record.box, reader.width, reader.height, "box")
                TargetTracker(cfg).start(reader.read(f), box)
            except SurgpathInputError as err:
                raise SurgpathInputError(
                    f"{t} box at frame {f}, {cfg.tracker!r} tracker: {err.message}",
                    path=err.path,
                ) from None
    return start


#: Options applied when a tracker is created by name without options (tuned for speed on
#: 720x576 video with no loss of accuracy in the benchmark; see benchmarks/results/tracking.md).
DEFAULT_OPTIONS: dict[str, dict[str, Any]] = {
    # no segmentation, colour names or 33 scales: 3-4x faster on a 40 px tip box, at about
    # 1 px more error (benchmarks/results/tracking.md)
    "csrt": {
        "scale": "auto",
        "min_side": 40.0,
        "use_segmentation": False,
        "use_color_names": False,
        "number_of_scales": 5,
        "padding": 2.0,
        "template_size": 96.0,
    },
    # a low peak threshold: KCF's own failure flag fires on motion blur; jumps and boxes
    # leaving the frame are caught by LostDetector instead
    "kcf": {"scale": "auto", "min_side": 40.0, "detect_thresh": 0.2},
    "mosse": {"scale": "auto", "min_side": 40.0},
    "csrt+tip": {},  # filled below: the tuned CSRT options
    "medianflow": {"scale": "auto", "min_side": 40.0},
}


DEFAULT_OPTIONS["csrt+tip"] = dict(DEFAULT_OPTIONS["csrt"])


def default_options(name: str) -> dict[str, Any]:
    """The options :func:`create_tracker` gets when a session names only the tracker.

    Parameters
    ----------
    name : str
        A tracker name (case-insensitive).

    Returns
    -------
    dict
        A copy; empty for trackers without tuned defaults.

    Raises
    ------
    SurgpathInputError
        An unknown tracker.
    """
    return dict(DEFAULT_OPTIONS.get(tracker_info(name).name, {}))


# ------------------------------------------------------------------ lost detection
@dataclass(frozen=True)
class LostParams:
    """When a tracked box is declared lost.

    The one size in pixels, ``min_jump_px``, is that of a 720x576 video
    (:data:`~surgpath.tracking.scale.REFERENCE_FRAME`): :class:`LostDetector` multiplies it
    by the frame's :func:`~surgpath.tracking.scale.frame_scale` (shorter side / 576, exactly
    1.0 at 720x576), as the tip locator does its sizes; a session file records it at
    720x576. The others are fractions and ratios of the box, which scale with it.

    Parameters
    ----------
    max_jump : float
        Largest centre move between consecutive frames, as a fraction of the box's larger
        side (a larger move is a jump: the tracker latched onto something else).
    min_jump_px : float
        The jump limit is never below this many pixels at 720x576 (``min_jump_px *
        frame_scale`` pixels of the video: 60 px at 1440x1152 for the default 30).
    max_size_change : float
        Largest ratio of box areas between consecutive frames.
    min_inside : float
        Smallest fraction of the box area that must lie inside the frame.
    min_contrast : float
        Smallest standard deviation of the frame's pixel values (:func:`frame_contrast`,
        its most varied colour channel, 0-255): below it the frame shows nothing (a blank,
        black or white frame: the light off, a cut, a dropped frame), the target is lost
        there and its tracker is not run on it (:meth:`LostDetector.sees_nothing`). A
        microscope frame's iris, pupil and sclera vary by far more (51-53 on the demo's
        video); an H.264 blank frame by 0, and one with a camera's noise of a few grey
        levels stays under the default. 0 turns the test off. The whole frame is measured,
        not the box: a box on the plain red reflex varies by no more than the noise.
    """

    max_jump: float = 1.0
    min_jump_px: float = 30.0
    max_size_change: float = 2.0
    min_inside: float = 0.5
    min_contrast: float = 4.0

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a JSON-ready dict.

        Returns
        -------
        dict of str to Any
            Every field by name (:func:`dataclasses.asdict`).
        """
        return asdict(self)

    def min_jump_for(self, shape: tuple[int, ...]) -> float:
        """The jump limit's floor in pixels of a frame of ``shape``.

        Parameters
        ----------
        shape : tuple of int
            The frame's shape ``(H, W[, 3])``.

        Returns
        -------
        float
            ``min_jump_px * frame_scale(shape)``: ``min_jump_px`` itself at 720x576.

        Examples
        --------
        >>> LostParams().min_jump_for((576, 720, 3)), LostParams().min_jump_for((384, 480, 3))
        (30.0, 20.0)
        """
        return self.min_jump_px * frame_scale(shape)


def centre_move(before: Sequence[float], after: Sequence[float]) -> tuple[float, float]:
    """How far a box's centre moved from ``before`` to ``after``, ``(dx, dy)`` in pixels.

    Parameters
    ----------
    before, after : (x, y, w, h)
        The two boxes; a NaN in either gives NaN.

    Returns
    -------
    tuple of float

    Examples
    --------
    >>> centre_move((10, 10, 20, 20), (14, 9, 24, 20))
    (6.0, -1.0)
    """
    a, b = before, after
    return (
        float(b[0] + b[2] / 2 - a[0] - a[2] / 2),
        float(b[1] + b[3] / 2 - a[1] - a[3] / 2),
    )


def box_inside_fraction(box: Box, shape: tuple[int, ...]) -> float:
    """Fraction of the box area inside a frame of ``shape`` (``(H, W, ...)``).

    Parameters
    ----------
    box : (x, y, w, h)
        In pixels.
    shape : tuple of int
        The frame's shape, height first.

    Returns
    -------
    float
        In [0, 1]; 0 for an empty or non-finite box.
    """
    x, y, w, h = box
    if not (w > 0 and h > 0) or not all(math.isfinite(v) for v in box):
        return 0.0
    ix = max(0.0, min(x + w, shape[1]) - max(x, 0.0))
    iy = max(0.0, min(y + h, shape[0]) - max(y, 0.0))
    return ix * iy / (w * h)


def frame_contrast(frame: np.ndarray, step: int = 16) -> float:
    """How much a frame's pixels vary: the largest per-channel standard deviation.

    Parameters
    ----------
    frame : ndarray, shape (H, W) or (H, W, C)
        The image.
    step : int
        Every ``step``-th row and column is measured (16: 1,620 of a 720x576 frame's
        pixels, about 20 microseconds).

    Returns
    -------
    float
        0-255 for uint8 images.

    Examples
    --------
    >>> img = np.full((64, 64, 3), 40, np.uint8)
    >>> frame_contrast(img)
    0.0
    >>> img[:, :32] = 60
    >>> frame_contrast(img)
    10.0
    """
    _, sd = cv2.meanStdDev(np.ascontiguousarray(frame[::step, ::step]))
    return float(sd.max())


class LostDetector:
    """Decides, frame by frame, whether a tracker's answer can be trusted.

    Parameters
    ----------
    params : LostParams, optional
        Thresholds.

    Notes
    -----
    The reference is the last box that was accepted. While a target is lost, the allowed
    jump grows with the number of frames since that box, so a tracker that finds the
    target again nearby is accepted again. The jump limit's floor follows the size of the
    frame checked (:meth:`LostParams.min_jump_for`).
    """

    def __init__(self, params: LostParams | None = None) -> None:
        self.params = params or LostParams()
        self.reference: Box | None = None
        self.frames_since = 0

    def reset(self, box: Box) -> None:
        """Accept ``box`` as the new reference (after a manual box or a re-init).

        Parameters
        ----------
        box : (x, y, w, h)
            The trusted box, in pixels; the count of frames since it restarts at 0.
        """
        self.reference = tuple(float(v) for v in box)  # type: ignore[assignment]
        self.frames_since = 0

    def shift(self, d: tuple[float, float]) -> None:
        """Move the reference box by ``d`` (the target was moved with the eye).

        Parameters
        ----------
        d : (dx, dy)
            Full-frame pixels.
        """
        if self.reference is not None:
            x, y, w, h = self.reference
            self.reference = (x + float(d[0]), y + float(d[1]), w, h)

    def sees_nothing(self, frame: np.ndarray) -> bool:
        """Whether ``frame`` holds no image (:func:`frame_contrast` under ``min_contrast``).

        A tracker is not run on such a frame (:class:`~surgpath.tracking.session.
        TargetTracker`): the tip locator made an end up in a blank region, and an OpenCV
        tracker learns its model from the frame (CSRT, run on the demo's video with ten
        grey frames in it, did not find the tool in the 110 frames after them).

        Parameters
        ----------
        frame : ndarray
            The next frame.

        Returns
        -------
        bool
            False without a reference (nothing tracked yet) or with the test off
            (``min_contrast`` 0).
        """
        if self.reference is None or not self.params.min_contrast > 0:
            return False
        return frame_contrast(frame) < self.params.min_contrast

    def skip(self) -> str:
        """Count a frame the tracker was not run on (:meth:`sees_nothing`) as lost.

        Returns
        -------
        str
            The reason, ``"no image"``; the reference stays.
        """
        self.frames_since += 1
        return "no image"

    def check(self, ok: bool, box: Box, shape: tuple[int, ...]) -> str | None:
        """Judge one tracker answer.

        Parameters
        ----------
        ok : bool
            The tracker's own success flag.
        box : (x, y, w, h)
            Its box.
        shape : tuple
            Frame shape ``(H, W[, 3])``: the frame the box is in (the jump limit is at least
            :meth:`LostParams.min_jump_for` it).

        Returns
        -------
        str or None
            None when the box is accepted (it becomes the reference); otherwise the reason:
            ``"tracker failure"``, ``"left the frame"``, ``"jump"`` (a centre move beyond
            ``max(min_jump_for(shape), max_jump * reference side)`` times the frames since
            the reference) or ``"size change"``.
        """
        self.frames_since += 1
        p = self.params
        reason: str | None = None
        if not ok or not all(math.isfinite(v) for v in box) or box[2] <= 0 or box[3] <= 0:
            reason = "tracker failure"
        elif box_inside_fraction(box, shape) < p.min_inside:
            reason = "left the frame"
        elif self.reference is not None:
            rx, ry, rw, rh = self.reference
            dx = (box[0] + box[2] / 2) - (rx + rw / 2)
            dy = (box[1] + box[3] / 2) - (ry + rh / 2)
            limit = max(p.min_jump_for(shape), p.max_jump * max(rw, rh)) * self.frames_since
            ratio = (box[2] * box[3]) / (rw * rh)
            if math.hypot(dx, dy) > limit:
                reason = "jump"
            elif not (1 / p.max_size_change <= ratio <= p.max_size_change):
                reason = "size change"
        if reason is None:
            self.reset(box)
        return reason
