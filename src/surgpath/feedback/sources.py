"""Where the trainee's samples come from: a trajectory replayed, or JSON lines from a device.

A source is an iterable of :class:`Sample`. Each sample carries the time it *arrived*
(``time.perf_counter()`` when it became available: the replay clock reached it, or its line
was read), from which the streamer measures its processing latency.

- :class:`ReplaySource`: the samples of a :class:`~surgpath.trajectory.Trajectory`, at real
  time (paced by the sample times) or as fast as possible.
- :class:`JsonLinesSource`: one JSON object a line, ``{"t": 0.033, "x": 1.2, "y": -0.4}``,
  from a live device on stdin (or any text stream); blank lines are skipped. With ``rate``
  the spacing of the sample times is checked against it (block medians, see the class).

A **lost sample** (the device or the tracker lost the instrument at that time) has NaN
values in every channel: a JSON line with ``null`` for every channel, a replayed
trajectory's gap row (an empty cell, as ``surgpath track`` writes a lost frame). The
streamer reports it and fills it once the next sample comes
(:func:`surgpath.feedback.stream.run_stream`).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import TextIO

import numpy as np

from surgpath.errors import SurgpathInputError
from surgpath.io_utils import JSON_ERRORS, is_finite_number, json_error_text
from surgpath.trajectory import Trajectory


@dataclass(frozen=True)
class Sample:
    """One trainee sample.

    Attributes
    ----------
    index : int
        0-based position in the stream.
    t : float
        Sample time in seconds (the source's clock).
    values : ndarray, shape (C,)
        The streamed channels, in the order of the source's ``channels``.
    arrival : float
        ``time.perf_counter()`` when the sample became available.
    """

    index: int
    t: float
    values: np.ndarray
    arrival: float


class ReplaySource:
    """Replay a trajectory's samples, at real time or as fast as possible.

    Parameters
    ----------
    traj : Trajectory
        The recorded path. A row with a NaN in ``channels`` (a gap: an empty cell, as
        ``surgpath track`` writes a lost frame) is replayed as a lost sample (NaN in every
        channel); an infinite value is refused.
    channels : sequence of str
        Channels to stream, in order (e.g. the guide's ``("x", "y")``).
    realtime : bool
        Pace the samples by their times (sample ``i`` arrives ``times[i] - times[0]``
        seconds after the first; ``speed`` scales that). False: as fast as possible.
    speed : float
        Replay speed factor for ``realtime`` (2.0: twice as fast as recorded).
    clock, sleep : callable
        Injected for tests (default ``time.perf_counter`` and ``time.sleep``).

    Examples
    --------
    >>> import numpy as np
    >>> t = Trajectory(np.arange(6.0).reshape(3, 2), ("x", "y"), rate=30.0)
    >>> [s.index for s in ReplaySource(t, ("x", "y"))]
    [0, 1, 2]
    """

    live = False

    def __init__(
        self,
        traj: Trajectory,
        channels: Sequence[str],
        realtime: bool = False,
        speed: float = 1.0,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        missing = [c for c in channels if c not in traj.channels]
        if missing:
            raise SurgpathInputError(
                f"trajectory {traj.trial_id + ' ' if traj.trial_id else ''}lacks channels "
                f"{missing} the model reads "
                f"(it has {list(traj.channels)})",
                path=traj.meta.get("path"),
            )
        if not (math.isfinite(speed) and speed > 0):
            raise SurgpathInputError(f"replay speed must be positive, got {speed}")
        self.channels = tuple(channels)
        data = traj.select(self.channels).data.copy()
        if np.isinf(data).any():
            row, col = np.argwhere(np.isinf(data))[0]
            raise SurgpathInputError(
                f"replayed trajectory has an infinite value (sample {int(row)}, channel "
                f"{self.channels[col]!r})",
                path=traj.meta.get("path"),
            )
        data[np.isnan(data).any(axis=1)] = np.nan  # a lost sample is lost in every channel
        self.data = data
        self.times = np.asarray(traj.times, dtype=np.float64)
        self.rate = float(traj.rate)
        self.realtime = bool(realtime)
        self.speed = float(speed)
        self.name = traj.meta.get("path")  # the file, for messages about its samples
        self._clock, self._sleep = clock, sleep

    @property
    def paced(self) -> bool:
        """Whether samples arrive at their own pace (real time), not as fast as possible.

        Returns
        -------
        bool
            The ``realtime`` option.
        """
        return self.realtime

    def __len__(self) -> int:
        return int(self.data.shape[0])

    def __iter__(self) -> Iterator[Sample]:
        t_first = float(self.times[0]) if len(self) else 0.0
        start = self._clock()
        for i in range(len(self)):
            t = float(self.times[i])
            if self.realtime:
                due = start + (t - t_first) / self.speed
                wait = due - self._clock()
                if wait > 0:
                    self._sleep(wait)
            yield Sample(i, t, self.data[i].copy(), self._clock())


def parse_sample_line(
    line: str,
    channels: Sequence[str],
    path: str = "<stdin>",
    line_no: int | None = None,
    allow_lost: bool = False,
) -> tuple[float, np.ndarray]:
    """Parse one JSON line ``{"t": .., "<channel>": .., ...}`` into ``(t, values)``.

    Parameters
    ----------
    line : str
        The text of the line.
    channels : sequence of str
        Required channel keys, in order; other keys are ignored.
    path, line_no : str, int
        Named in the error message.
    allow_lost : bool
        Accept a lost sample: ``null`` for every channel (``t`` still a number); its
        values are NaN.

    Returns
    -------
    t : float
    values : ndarray, shape (len(channels),)

    Raises
    ------
    SurgpathInputError
        Not a JSON object, ``t`` or a channel missing, or a value not a finite number (a
        ``null`` only as a lost sample's, in every channel at once).

    Examples
    --------
    >>> parse_sample_line('{"t": 0.5, "x": 1, "y": 2}', ("x", "y"))
    (0.5, array([1., 2.]))
    >>> parse_sample_line('{"t": 0.5, "x": null, "y": null}', ("x", "y"), allow_lost=True)
    (0.5, array([nan, nan]))
    """
    try:
        obj = json.loads(line)
    except json.JSONDecodeError as err:
        raise SurgpathInputError(f"not a JSON line ({err.msg})", path=path, line=line_no) from None
    except JSON_ERRORS as err:  # too many digits, too deep
        raise SurgpathInputError(
            f"not a JSON line ({json_error_text(err)})", path=path, line=line_no
        ) from None
    if not isinstance(obj, dict):
        raise SurgpathInputError(
            'expected a JSON object like {"t": 0.0, "x": 0.0, "y": 0.0}', path=path, line=line_no
        )
    keys = ("t", *channels)
    missing = [k for k in keys if k not in obj]
    if missing:
        raise SurgpathInputError(
            f"missing keys {missing} (a sample needs {list(keys)})", path=path, line=line_no
        )
    nulls = [k for k in channels if obj[k] is None]
    if allow_lost and nulls:
        if len(nulls) < len(channels):
            raise SurgpathInputError(
                f"{nulls[0]!r} is null but {[k for k in channels if k not in nulls]} are not: "
                "a lost sample has null in every channel",
                path=path,
                line=line_no,
            )
        if not is_finite_number(obj["t"]):
            raise SurgpathInputError(
                f"'t' must be a finite number, got {obj['t']!r}", path=path, line=line_no
            )
        return float(obj["t"]), np.full(len(channels), np.nan)
    vals = []
    for k in keys:
        v = obj[k]
        if not is_finite_number(v):
            raise SurgpathInputError(
                f"{k!r} must be a finite number, got {v!r}", path=path, line=line_no
            )
        vals.append(float(v))
    return vals[0], np.asarray(vals[1:], dtype=np.float64)


class JsonLinesSource:
    """Samples as JSON lines from a text stream (a live device on stdin).

    Parameters
    ----------
    stream : iterable of str
        Lines, e.g. ``sys.stdin``.
    channels : sequence of str
        Keys every line must have besides ``t`` (the guide's channels).
    name : str
        Named in error messages (``<stdin>``).
    clock : callable
        ``time.perf_counter`` by default.
    rate : float, optional
        The sampling rate the samples must have (Hz; the stream's): checked on each block
        of ``rate_block`` consecutive spacings of ``t``, whose median must be within
        ``rate_tolerance`` (relative) of ``1 / rate``. A median is robust to a live device's
        jitter and to the odd late or missing sample; a device at another rate (15 or 60 Hz
        for a 30 Hz model, whose velocities the model would misread by a factor of 2) is
        refused after the first block (``rate_block + 1`` samples, half a second at 30 Hz).
    rate_block : int
        Spacings per check (default 16).
    rate_tolerance : float
        Relative tolerance of the median spacing (default 0.2, so that a jitter of 30 % on
        every sample passes: at 0.15, 52 of 200 seeded 200-sample streams with it were
        refused, at 0.2 two; 29.97 against 30 Hz is fine). The cost: 30 Hz samples sent
        as a 25 Hz stream, 16.7 % off, pass (25 Hz samples for a 30 Hz stream, 20 % off,
        are refused only by rounding), so the stream's rate must be given as the device's.
    rate_from : str
        What set ``rate``, in the refusal's words (``"... but {rate_from} {rate} Hz"``;
        default ``"the expert is sampled at"``).
    advice : str
        Appended to the refusal (e.g. how to give the device's own rate).

    Notes
    -----
    Lines are read as they come (a live source: :attr:`paced` is True); ``t`` must increase
    strictly. A line with ``null`` in every channel is a lost sample (NaN values). A
    malformed line, or a block of samples at the wrong rate, raises
    :class:`SurgpathInputError` naming its line number.
    """

    live = True
    paced = True

    def __init__(
        self,
        stream: Iterable[str] | TextIO,
        channels: Sequence[str],
        name: str = "<stdin>",
        clock: Callable[[], float] = time.perf_counter,
        rate: float | None = None,
        rate_block: int = 16,
        rate_tolerance: float = 0.2,
        rate_from: str = "the expert is sampled at",
        advice: str = "",
    ) -> None:
        if rate is not None and not (math.isfinite(rate) and rate > 0):
            raise SurgpathInputError(f"the input's sampling rate must be positive, got {rate}")
        if rate_block < 1 or not rate_tolerance > 0:
            raise SurgpathInputError("rate_block must be >= 1 and rate_tolerance positive")
        self.stream = stream
        self.channels = tuple(channels)
        self.name = name
        self.rate = None if rate is None else float(rate)
        self.rate_block = int(rate_block)
        self.rate_tolerance = float(rate_tolerance)
        self.rate_from = str(rate_from)
        self.advice = str(advice)
        self._clock = clock

    def _check_rate(self, spacings: list[float], first: int, line_no: int) -> None:
        """Refuse the block of ``spacings`` (after sample ``first``) if off :attr:`rate`."""
        assert self.rate is not None
        median = float(np.median(spacings))
        period = 1.0 / self.rate
        if abs(median - period) > self.rate_tolerance * period:
            raise SurgpathInputError(
                f"samples {first}-{first + len(spacings)} are {median:.4g} s apart (median; "
                f"{1.0 / median:.3g} Hz) but {self.rate_from} {self.rate:g} Hz "
                f"({period:.4g} s): send samples at {self.rate:g} Hz (the velocities would "
                f"be misread){self.advice}",
                path=self.name,
                line=line_no,
            )

    def __iter__(self) -> Iterator[Sample]:
        index = 0
        last_t = -math.inf
        spacings: list[float] = []
        for line_no, line in enumerate(self.stream, start=1):
            arrival = self._clock()
            if not line.strip():
                continue
            t, vals = parse_sample_line(line, self.channels, self.name, line_no, allow_lost=True)
            if not t > last_t:
                raise SurgpathInputError(
                    f"sample time t={t:g} does not increase (previous {last_t:g})",
                    path=self.name,
                    line=line_no,
                )
            if self.rate is not None and index > 0:
                spacings.append(t - last_t)
                if len(spacings) == self.rate_block:
                    self._check_rate(spacings, index - self.rate_block, line_no)
                    spacings = []
            last_t = t
            yield Sample(index, t, vals, arrival)
            index += 1
