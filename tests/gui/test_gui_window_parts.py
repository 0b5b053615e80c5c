"""The main window is put together from mixins: Qt must still reach their event overrides.

The drag-and-drop handlers live in :mod:`surgpath.gui.session_files`, not on
:class:`MainWindow` itself; these events go through Qt's own dispatch (``sendEvent``), not a
direct Python call, so they fail if the overrides are no longer seen by Qt.
"""

from __future__ import annotations

from PySide6 import QtCore, QtGui, QtWidgets


def _mime(path) -> QtCore.QMimeData:
    mime = QtCore.QMimeData()
    mime.setUrls([QtCore.QUrl.fromLocalFile(str(path))])
    return mime


def test_drag_and_drop_reach_the_file_handlers_through_qt(make_window, tmp_path):
    w = make_window(autosave=False, interactive=False)
    mime = _mime(tmp_path / "absent.csv")
    where = (
        QtCore.QPointF(200, 200),
        QtCore.Qt.DropAction.CopyAction,
        mime,
        QtCore.Qt.MouseButton.NoButton,
        QtCore.Qt.KeyboardModifier.NoModifier,
    )
    enter = QtGui.QDragEnterEvent(*where)
    enter.ignore()
    QtWidgets.QApplication.sendEvent(w, enter)
    assert enter.isAccepted()  # QMainWindow alone ignores drags with URLs

    drop = QtGui.QDropEvent(*where)
    QtWidgets.QApplication.sendEvent(w, drop)
    # a dropped .csv is a suggested path: this one is missing, so the window says so
    assert w.messages and w.messages[-1][0] == "Cannot load the suggested path"
    assert "absent.csv" in w.messages[-1][1]
    assert w.suggested is None


def test_the_window_keeps_its_module_level_names():
    from surgpath.gui import main_window

    assert main_window.default_session_path("/a/b/clip.mp4").as_posix() == (
        "/a/b/clip.session.json"
    )
    assert main_window.TARGETS == ("pupil", "tool")
    assert main_window.PlotOptions().export_options() == {
        "units": "mm",
        "pupil_diameter_mm": 11.71,
    }


def test_each_target_offers_only_the_trackers_that_can_follow_it(make_window):
    # Oracle: the rule `surgpath track` enforces (check_tracker_for_target): the pupil
    # locator follows only the pupil, the tip locators only the tool; box trackers both.
    from surgpath.tracking.trackers import check_tracker_for_target

    w = make_window(autosave=False, interactive=False)
    for target, c in w.target_controls.items():
        names = [c.tracker.itemText(i) for i in range(c.tracker.count())]
        assert names and "csrt" in names
        for n in names:
            assert check_tracker_for_target(target, n) == n
    tool = [w.target_controls["tool"].tracker.itemText(i) for i in range(5)]
    assert "pupil" not in tool and tool[0] == "tip"
