"""The channels of a suggested path that follow from its positions.

A suggestion changes the model's position channels (``x, y``). A tracked trainee path
carries more: their derivatives (``vx .. ay``, Savitzky-Golay, the window recorded in the
sidecar's ``provenance.kinematics``), the ``speed``, the tool's absolute position
(``x_abs, y_abs``: the tool centre from the image's corner, in the same units and scale as
``x, y``) and its pixels (``tool_x_px, tool_y_px``), each with derivatives. Copied from
the trainee, they would describe another path than the suggestion's, so each is moved
with it:

- ``c_abs`` moves by the change of ``c`` (the same scale: ``c = (tool - pupil) * s``,
  ``c_abs = tool * s``, ``s`` the frame's scale);
- ``tool_c_px`` moves by that change over the frame's scale, read from the trainee's own
  row as ``c_abs / tool_c_px`` (1 for a path in pixels);
- every derivative of a moved channel is taken again, by the filter the trainee's file
  records (Savitzky-Golay of its window and order, per unbroken segment) or, without that
  record, by ``numpy.gradient`` over the times;
- ``speed`` is the norm of the new velocities of the position channels.

What the suggestion does not move stays the trainee's: the pupil (``pupil_*``), ``gap``,
``interpolated``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from surgpath.trajectory import Trajectory

__all__ = ["derivative_names", "moved_channels"]


def derivative_names(channel: str) -> tuple[str, str]:
    """The velocity and acceleration channels of a position channel, by the tracker's names.

    Parameters
    ----------
    channel : str
        ``x``, ``x_abs`` or ``tool_x_px`` (any axis name).

    Returns
    -------
    (str, str)

    Examples
    --------
    >>> derivative_names("x"), derivative_names("y_abs"), derivative_names("tool_x_px")
    (('vx', 'ax'), ('vy_abs', 'ay_abs'), ('tool_vx_px', 'tool_ax_px'))
    """
    if channel.startswith("tool_") and channel.endswith("_px"):
        axis = channel[len("tool_") : -len("_px")]
        return f"tool_v{axis}_px", f"tool_a{axis}_px"
    if channel.endswith("_abs"):
        axis = channel[: -len("_abs")]
        return f"v{axis}_abs", f"a{axis}_abs"
    return f"v{channel}", f"a{channel}"


def _filter(traj: Trajectory) -> tuple[int, int] | None:
    """The Savitzky-Golay window (samples) and order of a tracked path's kinematics
    (:func:`surgpath.tracking.kinematics.trajectory_savgol_params`), or None for a path
    whose file records none."""
    prov = traj.meta.get("provenance")
    if not (isinstance(prov, dict) and isinstance(prov.get("kinematics"), dict)):
        return None
    from surgpath.tracking.kinematics import trajectory_savgol_params

    return trajectory_savgol_params(traj)


def _derivatives(
    values: np.ndarray, times: np.ndarray, rate: float, sg: tuple[int, int] | None
) -> tuple[np.ndarray, np.ndarray]:
    if sg is not None:
        from surgpath.tracking.kinematics import savgol_derivatives

        return savgol_derivatives(values, rate, sg[0], sg[1])
    v = np.gradient(values, times)
    return v, np.gradient(v, times)


def moved_channels(novice: Trajectory, channels: Sequence[str], new: np.ndarray) -> np.ndarray:
    """``novice``'s data with the model channels set to ``new`` and what follows from them.

    Parameters
    ----------
    novice : Trajectory
        The trainee's path.
    channels : sequence of str
        The model's channels, the columns of ``new``.
    new : ndarray, shape (T, len(channels))
        The suggested values of those channels.

    Returns
    -------
    ndarray, shape (T, C)
        ``novice.data`` with the channels moved (see the module's description).

    Examples
    --------
    >>> t = Trajectory(
    ...     np.column_stack([np.zeros(5), np.zeros(5), np.ones(5) * 10, np.ones(5) * 20]),
    ...     ("x", "vx", "x_abs", "tool_x_px"), 1.0)
    >>> data = moved_channels(t, ("x",), np.arange(5.0)[:, None])
    >>> data[:, 1].tolist()  # x = t s: 1 a second
    [1.0, 1.0, 1.0, 1.0, 1.0]
    >>> data[:, 2].tolist(), data[:, 3].tolist()  # 2 px a unit: x_abs / tool_x_px = 0.5
    ([10.0, 11.0, 12.0, 13.0, 14.0], [20.0, 22.0, 24.0, 26.0, 28.0])
    """
    names = list(novice.channels)
    data = np.array(novice.data, dtype=np.float64, copy=True)
    col = {c: i for i, c in enumerate(names)}
    moved: list[str] = []
    for j, ch in enumerate(channels):
        old = data[:, col[ch]].copy()
        data[:, col[ch]] = new[:, j]
        moved.append(ch)
        delta = new[:, j] - old
        absolute, pixels = f"{ch}_abs", f"tool_{ch}_px"
        if absolute in col:
            abs_old = data[:, col[absolute]].copy()
            data[:, col[absolute]] = abs_old + delta
            moved.append(absolute)
            if pixels in col:
                px_old = data[:, col[pixels]]
                with np.errstate(divide="ignore", invalid="ignore"):
                    scale = np.where(np.abs(px_old) > 1e-12, abs_old / px_old, np.nan)
                    data[:, col[pixels]] = px_old + delta / scale
                moved.append(pixels)
    sg = _filter(novice)
    for ch in moved:
        v_name, a_name = derivative_names(ch)
        if v_name not in col and a_name not in col:
            continue
        v, a = _derivatives(data[:, col[ch]], np.asarray(novice.times), novice.rate, sg)
        for name, value in ((v_name, v), (a_name, a)):
            if name in col:
                data[:, col[name]] = value
    velocities = [f"v{c}" for c in channels]
    if "speed" in col and velocities and all(v in col for v in velocities):
        data[:, col["speed"]] = np.sqrt(sum(data[:, col[v]] ** 2 for v in velocities))
    return data
