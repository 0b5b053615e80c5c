"""GUI audit (session 18): the export says when it is shorter than the frames tracked, and
it is the CSV ``surgpath track`` writes for the same boxes, to the last digit.

Oracles: :func:`surgpath.tracking.kinematics.coverage_warning` on the CSV written (the
words ``surgpath track`` warns with), and ``surgpath track`` itself run on the same boxes.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from gui_helpers import int_box, wait_idle
from PySide6 import QtWidgets

pytestmark = pytest.mark.gui


def _losing_tool(monkeypatch, after: int = 20) -> None:
    """The tool's tracker loses the tool after ``after`` steps (as tests/tracking do)."""
    from surgpath.tracking import session as session_mod

    step = session_mod.TargetTracker.step

    def losing_step(self, frame):
        rec = step(self, frame)
        self._steps = getattr(self, "_steps", 0) + 1
        if self.config.tracker == session_mod.default_config("tool").tracker and (
            self._steps > after
        ):
            return session_mod.BoxRecord(rec.box, "lost", "jump")
        return rec

    monkeypatch.setattr(session_mod.TargetTracker, "step", losing_step)


def test_export_says_when_lost_end_frames_are_left_out(
    qtbot, make_window, video_copy, tmp_path, monkeypatch
):
    from surgpath.tracking.kinematics import coverage_warning
    from surgpath.trajectory import read_trajectory

    _losing_tool(monkeypatch)
    video, truth = video_copy
    w = make_window(autosave=False)
    assert w.open_video(video)
    w.set_box("pupil", int_box(truth[0], 1), frame=0)
    w.set_box("tool", int_box(truth[0], 5), frame=0)
    assert w.start_tracking(40)  # frames 0..39; the tool is lost from frame 21 on
    wait_idle(qtbot, w)
    n = len(w.messages)
    out = tmp_path / "short.tool.csv"
    assert w.export_csv(out)
    traj = read_trajectory(out, allow_nan=True)
    assert list(traj.frames) == list(range(21))  # the lost end is left out, not gap rows
    expected = coverage_warning(traj, 0, 40)  # what `surgpath track` would warn
    assert expected is not None and "19 at the end left out" in expected
    assert len(w.messages) == n + 1  # one message the user sees ...
    title, text = w.messages[-1]
    assert expected in text and str(out) in text and "shorter" in title
    boxes = w.findChildren(QtWidgets.QMessageBox, "surgpath-message")
    assert boxes and boxes[-1].isVisible() and expected in boxes[-1].text()
    assert expected in w.statusBar().currentMessage()  # ... and the status bar


def test_export_covering_every_frame_tracked_has_no_warning(
    qtbot, make_window, video_copy, tmp_path
):
    video, truth = video_copy
    w = make_window(autosave=False)
    assert w.open_video(video)
    for f in range(30):  # both boxes on every frame: nothing left out
        w.session.set_box("pupil", f, truth[f, 1:5])
        w.session.set_box("tool", f, truth[f, 5:9])
    w.refresh_session_views()
    n = len(w.messages)
    assert w.export_csv(tmp_path / "full.tool.csv")
    assert len(w.messages) == n  # no message
    status = w.statusBar().currentMessage()
    assert status.startswith("exported") and "warning" not in status


def test_gui_export_is_the_cli_csv_of_the_same_boxes(
    qtbot, make_window, rendered_copy, tmp_path, capsys
):
    """A synthetic video's sidecar diameter (7.98011... mm, not the box's 0.01 mm) scales
    the window's export as it scales `surgpath track`'s: the same CSV, to 1e-9."""
    from surgpath.cli import main
    from surgpath.tracking.render import rendered_pupil_diameter_mm

    video, truth = rendered_copy
    known = rendered_pupil_diameter_mm(video)
    assert known is not None and round(known, 2) != known  # more digits than the box shows
    pupil, tool = int_box(truth[0], 1), int_box(truth[0], 5)
    w = make_window(autosave=False)
    assert w.open_video(video)
    w.set_box("pupil", pupil, frame=0)
    w.set_box("tool", tool, frame=0)
    assert w.start_tracking(30)
    wait_idle(qtbot, w)
    gui = tmp_path / "gui.tool.csv"
    assert w.export_csv(gui)
    cli = tmp_path / "cli.tool.csv"
    box = lambda b: ",".join(f"{v:g}" for v in b)  # noqa: E731
    code = main(
        ["track", str(video), "--pupil", box(pupil), "--tool", box(tool), "--stop-frame", "30",
         "--out", str(cli)]
    )  # fmt: skip
    capsys.readouterr()
    assert code == 0
    a = np.genfromtxt(gui, delimiter=",", names=True)
    b = np.genfromtxt(cli, delimiter=",", names=True)
    assert a.dtype.names == b.dtype.names and len(a) == len(b) == 30
    for c in a.dtype.names:
        np.testing.assert_allclose(a[c], b[c], rtol=0, atol=1e-9, equal_nan=True, err_msg=c)
    assert w.plot_options.pupil_diameter_mm == known  # exactly, though the box shows 0.01
    meta = [json.loads(p.with_suffix(".json").read_text())["meta"] for p in (gui, cli)]
    assert meta[0]["pupil_diameter_mm"] == meta[1]["pupil_diameter_mm"] == known
    assert f"{known:g} mm" in w.statusBar().currentMessage()


def test_a_diameter_the_user_sets_is_the_one_the_box_shows(make_window, rendered_copy):
    from surgpath.tracking.render import rendered_pupil_diameter_mm

    video, _ = rendered_copy
    known = rendered_pupil_diameter_mm(video)
    w = make_window(autosave=False)
    assert w.open_video(video)
    assert w.diameter_spin.value() == pytest.approx(known, abs=0.005)
    w.diameter_spin.setValue(8.25)
    assert w.plot_options.pupil_diameter_mm == 8.25
    w.diameter_spin.setValue(round(known, 2))  # back to the shown value: the user's now
    assert w.plot_options.pupil_diameter_mm == round(known, 2)
    assert w.open_video(video)  # the sidecar's exact value again on reopening
    assert w.plot_options.pupil_diameter_mm == known
