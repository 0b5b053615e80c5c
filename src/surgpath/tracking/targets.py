"""The targets of a tracking session: a box record, how a target is tracked, and the
per-frame work of tracking one target.

:class:`BoxRecord` is one target's box in one frame with its source (``manual``,
``tracked``, ``interpolated`` or ``lost``); :class:`TargetConfig` says how a target is
tracked (tracker, highlight removal, lost-target thresholds) and reads and writes the form
stored in session files and sidecars; :class:`TargetTracker` runs one frame of it
(highlight removal, the tracker, lost detection). A
:class:`~surgpath.tracking.session.TrackingSession` holds one of each per target, and
``surgpath track-eval`` runs the same :class:`TargetTracker`, so each measures what the
other does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import check_known_keys, is_finite_number
from surgpath.tracking.reflections import ReflectionParams, remove_reflections_in_box
from surgpath.tracking.trackers import (
    DEFAULT_PUPIL_TRACKER,
    DEFAULT_TOOL_TRACKER,
    Box,
    BoxTracker,
    LostDetector,
    LostParams,
    centre_move,
    create_tracker,
    default_options,
    tracker_info,
)

SOURCES = ("manual", "tracked", "interpolated", "lost")
_NONE, _MANUAL, _TRACKED, _INTERP, _LOST = 0, 1, 2, 3, 4
_CODE = {"manual": _MANUAL, "tracked": _TRACKED, "interpolated": _INTERP, "lost": _LOST}
_NAME = {v: k for k, v in _CODE.items()}
DEFAULT_TARGETS = ("pupil", "tool")
#: Reflection removal per target by default (chosen by the track-eval benchmark,
#: benchmarks/results/tracking.md): the tip locator ignores corneal reflections touching
#: the metal by itself and is more accurate without inpainting near the tip (1.91 vs
#: 2.22 px); the pupil locator ignores highlights by itself, so removal there only costs
#: time (0.80 vs 0.81 px).
DEFAULT_REFLECTIONS = {"pupil": False, "tool": False}
#: The largest reflection ``kernel_size`` (the top-hat's diameter, px at 720x576) a session
#: file may set: highlights are small spots, and the element grows with the square of it.
MAX_REFLECTION_KERNEL_PX = 1001
#: The largest reflection ``dilate`` and ``inpaint_radius`` (px at 720x576) a session file
#: may set.
MAX_REFLECTION_DILATE_PX = 100


# ------------------------------------------------------------------ records and config
@dataclass(frozen=True)
class BoxRecord:
    """The box of one target in one frame.

    Parameters
    ----------
    box : (x, y, w, h)
        Top-left corner and size in pixels. For a ``lost`` record it is the tracker's
        rejected answer (NaN when it gave none); do not use it as a position.
    source : str
        ``manual``, ``tracked``, ``interpolated`` or ``lost``.
    reason : str, optional
        For ``lost``: why (``tracker failure``, ``left the frame``, ``jump``, ``size change``).
    """

    box: Box
    source: str
    reason: str | None = None

    @property
    def center(self) -> tuple[float, float]:
        """Box centre ``(x, y)`` in pixels.

        Returns
        -------
        tuple of (float, float)
            ``(x + w / 2, y + h / 2)`` of ``box``.
        """
        x, y, w, h = self.box
        return (x + w / 2.0, y + h / 2.0)

    @property
    def usable(self) -> bool:
        """True unless the record is ``lost``.

        Returns
        -------
        bool
            False when ``source`` is ``"lost"``, True otherwise.
        """
        return self.source != "lost"


@dataclass(frozen=True)
class TargetConfig:
    """How one target is tracked.

    Parameters
    ----------
    tracker : str
        Tracker name (:func:`surgpath.tracking.trackers.available_trackers`).
    reflections : bool
        Remove specular highlights around the target before tracking.
    tracker_options : dict, optional
        Options for :func:`create_tracker`; None means the tuned defaults of
        :func:`surgpath.tracking.trackers.default_options`.
    reflection_params : ReflectionParams
        Highlight removal parameters. Its sizes in pixels (``kernel_size``, ``dilate``,
        ``inpaint_radius``) are those of a 720x576 video, and so recorded in session files
        and sidecars; :meth:`clean` multiplies them by the frame's
        :func:`~surgpath.tracking.scale.frame_scale` (exactly 1.0 at 720x576).
    lost_params : LostParams
        Lost-target thresholds; ``min_jump_px`` is at 720x576 (so recorded) and follows the
        frame size likewise (:meth:`~surgpath.tracking.trackers.LostParams.min_jump_for`).
    reflection_margin : float, optional
        The cleaned region reaches this many box sizes beyond the box; default 0.35 for
        the ``pupil`` locator (its search region) and 1.5 for the box trackers (their
        search window reaches about that far).
    """

    tracker: str
    reflections: bool = False
    tracker_options: dict[str, Any] | None = None
    reflection_params: ReflectionParams = field(default_factory=ReflectionParams)
    lost_params: LostParams = field(default_factory=LostParams)
    reflection_margin: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "tracker", tracker_info(self.tracker).name)

    def margin(self) -> float:
        """The reflection-removal region margin in box sizes.

        Returns
        -------
        float
            ``reflection_margin`` when set, else 0.35 for the ``pupil`` tracker and 1.5 for
            the others.
        """
        if self.reflection_margin is not None:
            return float(self.reflection_margin)
        return 0.35 if self.tracker == "pupil" else 1.5

    def clean(
        self, frame: np.ndarray, box: Box, out: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Remove reflections around ``box`` as this target's tracker does.

        The sizes of ``reflection_params`` (at 720x576) are scaled by the frame's
        :func:`~surgpath.tracking.scale.frame_scale`
        (:func:`~surgpath.tracking.reflections.remove_reflections_in_box`).

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3), uint8
            The whole BGR video frame (not modified).
        box : (x, y, w, h)
            The target's box (the region cleaned reaches :meth:`margin` box sizes beyond).
        out : ndarray, optional
            A frame-sized buffer for the result.

        Returns
        -------
        clean : ndarray
            The frame the tracker sees (``frame`` itself when reflection removal is off).
        mask : ndarray, shape (H, W), uint8
            255 where highlights were removed (all zero when removal is off).
        """
        if not self.reflections:
            return frame, np.zeros(frame.shape[:2], np.uint8)
        return remove_reflections_in_box(
            frame, box, self.reflection_params, margin=self.margin(), out=out
        )

    def reflection_mask(self, frame: np.ndarray, box: Box, preview: bool = False) -> np.ndarray:
        """The reflection mask this target's tracker uses around ``box`` in ``frame``.

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3), uint8
            BGR frame.
        box : (x, y, w, h)
            The target's box in that frame.
        preview : bool
            With reflection removal off the tracker removes nothing (an all-zero mask);
            ``preview=True`` gives the mask it would use if removal were switched on
            (e.g. to show the user what switching it on would do).

        Returns
        -------
        ndarray, shape (H, W), uint8
            255 where highlights are removed before tracking, 0 elsewhere.

        Examples
        --------
        >>> import numpy as np, cv2
        >>> img = np.full((120, 120, 3), 90, np.uint8)
        >>> _ = cv2.circle(img, (60, 60), 3, (255, 255, 255), -1)
        >>> cfg = TargetConfig("csrt", reflections=True)
        >>> int(cfg.reflection_mask(img, (40, 40, 40, 40))[60, 60])
        255
        >>> int(TargetConfig("csrt").reflection_mask(img, (40, 40, 40, 40)).max())
        0
        """
        config = replace(self, reflections=True) if preview else self
        return config.clean(frame, box)[1]

    def options(self) -> dict[str, Any]:
        """The options passed to :func:`create_tracker`.

        Returns
        -------
        dict of str to Any
            A copy of ``tracker_options``, or the tracker's :func:`default_options` when
            that is None.
        """
        if self.tracker_options is None:
            return default_options(self.tracker)
        return dict(self.tracker_options)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (as stored in session files and trajectory sidecars).

        Returns
        -------
        dict of str to Any
            ``tracker``, ``reflections``, ``tracker_options`` (:meth:`options`),
            ``reflection_params``, ``lost_params`` and ``reflection_margin`` (:meth:`margin`).
        """
        return {
            "tracker": self.tracker,
            "reflections": bool(self.reflections),
            "tracker_options": self.options(),
            "reflection_params": self.reflection_params.to_dict(),
            "lost_params": self.lost_params.to_dict(),
            "reflection_margin": self.margin(),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TargetConfig:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        d : dict
            With ``tracker``; ``reflections``, ``tracker_options``, ``reflection_params``,
            ``lost_params`` and ``reflection_margin`` are optional.

        Returns
        -------
        TargetConfig

        Raises
        ------
        SurgpathInputError
            Not a dict or no ``tracker``, an unknown tracker, a value of the wrong JSON
            type (``reflections`` must be ``true``/``false``, ``tracker_options`` an
            object, ``reflection_margin`` a number >= 0), ``tracker_options`` the tracker
            does not take (it is created with them, as tracking will), or unknown or
            invalid reflection or lost parameters (each of its field's type and range; a
            reflection ``kernel_size`` at most :data:`MAX_REFLECTION_KERNEL_PX`, ``dilate``
            and ``inpaint_radius`` at most :data:`MAX_REFLECTION_DILATE_PX`, all pixels at
            720x576, as is ``lost_params.min_jump_px``); the message names the field.
        """
        if not isinstance(d, dict) or "tracker" not in d:
            raise SurgpathInputError("a target config must be an object with 'tracker'")
        tracker, reflections = d["tracker"], d.get("reflections", False)
        options, margin = d.get("tracker_options"), d.get("reflection_margin")
        if not isinstance(tracker, str):
            raise SurgpathInputError(f"tracker must be a tracker name, got {tracker!r}")
        if not isinstance(reflections, bool):
            raise SurgpathInputError(f"reflections must be true or false, got {reflections!r}")
        if options is not None and not isinstance(options, dict):
            raise SurgpathInputError(
                f"tracker_options must be an object, got {type(options).__name__}"
            )
        if margin is not None and not (is_finite_number(margin) and margin >= 0):
            raise SurgpathInputError(
                f"reflection_margin must be a number >= 0 (box sizes), got {margin!r}"
            )
        reflection = _checked_params(
            ReflectionParams,
            d.get("reflection_params", {}),
            "reflection_params",
            {
                "min_blob_fill": (0.0, 1.0),
                "max_elongation": (1.0, math.inf),
                # sizes in pixels: a structuring element or a dilation far beyond any
                # highlight only costs memory and time (10**9 would not fit in memory)
                "kernel_size": (3, MAX_REFLECTION_KERNEL_PX),
                "dilate": (0, MAX_REFLECTION_DILATE_PX),
                "inpaint_radius": (0.0, MAX_REFLECTION_DILATE_PX),
            },
        )
        lost = _checked_params(
            LostParams,
            d.get("lost_params", {}),
            "lost_params",
            {
                "max_jump": (0.0, math.inf),
                "min_jump_px": (0.0, math.inf),
                "max_size_change": (1.0, math.inf),
                "min_inside": (0.0, 1.0),
                "min_contrast": (0.0, 255.0),
            },
        )
        config = cls(
            tracker=tracker,
            reflections=reflections,
            tracker_options=options,
            reflection_params=reflection,
            lost_params=lost,
            reflection_margin=margin,
        )
        if options is not None:  # the tracker takes them (names, types, ranges), as tracking will
            try:
                create_tracker(config.tracker, **options)
            except SurgpathInputError as err:
                raise SurgpathInputError(f"tracker_options: {err.message}") from None
            except (TypeError, ValueError, OverflowError) as err:
                raise SurgpathInputError(
                    f"tracker_options: not options of the {config.tracker!r} tracker ({err})"
                ) from None
        return config


def _checked_params(
    cls: Any, values: Any, name: str, ranges: dict[str, tuple[float, float]]
) -> Any:
    """``cls`` (:class:`ReflectionParams` or :class:`LostParams`) from a session file's
    object ``name``: only its fields (:func:`~surgpath.io_utils.check_known_keys`, as
    :meth:`ReflectionParams.from_dict` does), every value of the JSON type of its field's
    default, and in ``ranges`` (inclusive) where given; a :class:`SurgpathInputError`
    naming the field."""
    if not isinstance(values, dict):
        raise SurgpathInputError(f"{name} must be an object, got {type(values).__name__}")
    check_known_keys(values, cls.__dataclass_fields__, name)
    for f in fields(cls):
        if f.name not in values:
            continue
        v, default = values[f.name], f.default
        lo, hi = ranges.get(f.name, (-math.inf, math.inf))
        if isinstance(default, bool):
            ok, kind = isinstance(v, bool), "true or false"
        elif isinstance(default, int):
            ok = isinstance(v, int) and not isinstance(v, bool) and lo <= v <= hi
            kind = "a whole number"
            if math.isfinite(hi):
                kind += f" in [{lo:g}, {hi:g}]"
        elif isinstance(default, float):
            ok = is_finite_number(v) and lo <= v <= hi
            kind = "a number"
            if math.isfinite(hi):
                kind += f" in [{lo:g}, {hi:g}]"
            elif math.isfinite(lo):
                kind += f" >= {lo:g}"
        elif isinstance(default, str):
            ok, kind = isinstance(v, str), "text"
        else:
            continue
        if not ok:
            raise SurgpathInputError(f"{name}.{f.name} must be {kind}, got {v!r}")
    try:
        return cls(**values)
    except SurgpathInputError as err:
        raise SurgpathInputError(f"{name}: {err.message}") from None


def default_config(target: str) -> TargetConfig:
    """The default :class:`TargetConfig` of a target (``pupil`` or ``tool``).

    Parameters
    ----------
    target : str
        ``pupil`` gets the pupil tracker; any other name the tool tracker.

    Returns
    -------
    TargetConfig
    """
    tracker = DEFAULT_PUPIL_TRACKER if target == "pupil" else DEFAULT_TOOL_TRACKER
    return TargetConfig(tracker=tracker, reflections=DEFAULT_REFLECTIONS.get(target, False))


class TargetTracker:
    """The per-frame work for one target: highlight removal, tracker, lost detection.

    The pixel sizes of the config's reflection and lost parameters (given at 720x576) are
    scaled by each frame's :func:`~surgpath.tracking.scale.frame_scale`, and the tip
    locator's by its own at ``init`` (:class:`~surgpath.tracking.tooltip.TipPixels`).

    Parameters
    ----------
    config : TargetConfig
        How to track.
    """

    def __init__(self, config: TargetConfig) -> None:
        self.config = config
        self.tracker: BoxTracker = create_tracker(config.tracker, **config.options())
        self.lost = LostDetector(config.lost_params)
        self._buffer: np.ndarray | None = None
        self.last_mask: np.ndarray | None = None

    def _clean(self, frame: np.ndarray, around: Box | None) -> np.ndarray:
        if not self.config.reflections or around is None:
            return frame
        if self._buffer is None or self._buffer.shape != frame.shape:
            self._buffer = np.empty_like(frame)
        clean, self.last_mask = self.config.clean(frame, around, out=self._buffer)
        return clean

    def start(self, frame: np.ndarray, box: Box) -> None:
        """(Re-)initialise on a trusted box (manual, or where tracking starts).

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3), uint8
            BGR frame (highlights are removed around ``box`` first when configured).
        box : (x, y, w, h)
            The target's box in that frame, in pixels; also the lost detector's reference.
        """
        self.tracker.init(self._clean(frame, box), box)
        self.lost.reset(box)

    def follow(self, shift: tuple[float, float]) -> bool:
        """Tell the tracker the eye moved by ``shift`` (px) since the last frame.

        Only a jump of the eye moves a tracker: the tip locator looks there next
        (:meth:`~surgpath.tracking.tooltip.TipLocator.follow`; ``csrt+tip`` passes it to
        its locator), a box tracker starts again where the image's jump took its box
        (:meth:`~surgpath.tracking.trackers.OpenCVTracker.follow`), and the lost detector's
        reference moves with them. The pupil locator has no ``follow``.

        Parameters
        ----------
        shift : (dx, dy)
            The pupil's move, full-frame pixels.

        Returns
        -------
        bool
            Whether the tracker moved.
        """
        follow = getattr(self.tracker, "follow", None)
        if follow is None or not follow(shift):
            return False
        self.lost.shift(shift)
        return True

    def step(self, frame: np.ndarray) -> BoxRecord:
        """Track into the next frame; a ``tracked`` or ``lost`` record.

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3), uint8
            The next BGR frame.

        Returns
        -------
        BoxRecord
            ``lost`` with the lost detector's reason when the tracker failed or its box was
            rejected.
        """
        if self.lost.sees_nothing(frame):  # a blank frame: nothing to learn or follow
            return BoxRecord(self.lost.reference, "lost", self.lost.skip())  # type: ignore[arg-type]
        around = self.lost.reference
        if around is not None and self.lost.frames_since > 0:
            grow = 1.0 + self.lost.frames_since
            x, y, w, h = around
            around = (x - w * (grow - 1) / 2, y - h * (grow - 1) / 2, w * grow, h * grow)
        ok, box = self.tracker.update(self._clean(frame, around))
        reason = self.lost.check(ok, box, frame.shape)
        if reason is None:
            return BoxRecord(box, "tracked")
        return BoxRecord(box, "lost", reason)


#: The most frames the pupil may have been lost for before it is found again for its move
#: since it was last seen to be given to the tool's tracker (:func:`eye_move`).
EYE_GAP_FRAMES = 10


def eye_move(
    pupil_boxes: np.ndarray,
    pupil_seen: np.ndarray,
    target_lost: np.ndarray,
    f: int,
    gap: int = EYE_GAP_FRAMES,
) -> tuple[float, float] | None:
    """The pupil's move into frame ``f`` that a target's tracker has not followed, or None.

    The move of the pupil box centre from frame ``f - 1``. When the pupil was lost in the
    frames before ``f`` (at most ``gap`` of them: the pupil locator finds the pupil again a
    frame after a jump beyond its search) and the target was lost in every one of them
    too, the move from the last frame the pupil was seen in: the target's tracker followed
    nothing meanwhile. Where the target was tracked meanwhile it followed the target
    itself, and there is no move to give.

    Parameters
    ----------
    pupil_boxes : ndarray, shape (N, 4)
        The pupil's boxes ``x, y, w, h`` per frame.
    pupil_seen : ndarray of bool, shape (N,)
        Whether the pupil's box in a frame is usable (not lost).
    target_lost : ndarray of bool, shape (N,)
        Whether the target was lost in a frame.
    f : int
        The frame the target is tracked into next; the caller checks that the pupil was
        tracked into it (a manual box there is a correction, not the eye's motion).
    gap : int
        The most lost pupil frames looked back over.

    Returns
    -------
    (dx, dy) or None
        Full-frame pixels; None also when ``f`` is 0 or the pupil is not seen in ``f``.

    Examples
    --------
    >>> boxes = np.array([[0, 0, 10, 10], [0, 0, 10, 10], [50, 0, 10, 10]], float)
    >>> eye_move(boxes, np.array([True, False, True]), np.array([False, True, False]), 2)
    (50.0, 0.0)
    >>> eye_move(boxes, np.array([True, False, True]), np.array([False, False, False]), 2)
    """
    if f < 1 or not pupil_seen[f]:
        return None
    g = f - 1
    while g >= 0 and not pupil_seen[g] and f - g <= gap:
        if not target_lost[g]:
            return None
        g -= 1
    if g < 0 or not pupil_seen[g]:
        return None
    return centre_move(pupil_boxes[g], pupil_boxes[f])


def validate_box(box: Sequence[float], width: int, height: int, what: str = "box") -> Box:
    """Check a user box: four finite numbers, positive size, inside the frame.

    Parameters
    ----------
    box : sequence of 4 floats
        ``x, y, w, h`` in pixels.
    width, height : int
        Frame size.
    what : str
        Name used in the error message (``"pupil box"``).

    Returns
    -------
    tuple of float

    Raises
    ------
    SurgpathInputError
        Wrong length, non-finite, zero or negative size, or not inside the frame.
    """
    try:
        vals = tuple(float(v) for v in box)
    except (TypeError, ValueError):
        raise SurgpathInputError(f"{what} must be 4 numbers x,y,w,h, got {box!r}") from None
    if len(vals) != 4 or not all(math.isfinite(v) for v in vals):
        raise SurgpathInputError(f"{what} must be 4 finite numbers x,y,w,h, got {box!r}")
    x, y, w, h = vals
    if w <= 0 or h <= 0:
        raise SurgpathInputError(f"{what} has zero or negative size ({w:g} x {h:g})")
    if x < 0 or y < 0 or x + w > width or y + h > height:
        raise SurgpathInputError(
            f"{what} {x:g},{y:g},{w:g},{h:g} is not inside the {width}x{height} frame"
        )
    return vals  # type: ignore[return-value]
