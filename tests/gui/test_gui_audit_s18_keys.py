"""GUI audit (session 18): one-key shortcuts give way to the focused input widget.

Up in a spin box steps its value, Down in a combo box picks the next item, Space presses
the focused button or toggles the focused check box; on the video, the timeline and the
plots the same keys seek and play, as the Playback menu lists them. Oracles: the widgets'
own values and the frame shown, counted by hand (1 s = 25 frames at 25 fps).
"""

from __future__ import annotations

import pytest
from PySide6 import QtCore, QtWidgets

pytestmark = pytest.mark.gui

K = QtCore.Qt.Key


def _ready(qtbot, make_window, video_copy):
    video, _ = video_copy
    w = make_window(autosave=False)
    assert w.open_video(video)
    w.activateWindow()
    qtbot.waitUntil(w.isActiveWindow, timeout=2000)
    w.seek(50)
    return w


def _focus(qtbot, widget) -> None:
    widget.setFocus()
    qtbot.waitUntil(lambda: QtWidgets.QApplication.focusWidget() is widget, timeout=2000)


def test_spin_boxes_step_their_value_with_the_arrows(qtbot, make_window, video_copy):
    w = _ready(qtbot, make_window, video_copy)
    for spin in (w.diameter_spin, w.track_frames, w.skill_panel.ratio):
        _focus(qtbot, spin)
        before = spin.value()
        qtbot.keyClick(spin, K.Key_Up)
        assert spin.value() == pytest.approx(before + spin.singleStep())
        assert w.current_frame == 50  # not 75: no seek
        qtbot.keyClick(spin, K.Key_Down)
        assert spin.value() == pytest.approx(before)
        assert w.current_frame == 50
    _focus(qtbot, w.frame_spin)  # the frame box: one frame (its step), not one second
    qtbot.keyClick(w.frame_spin, K.Key_Up)
    assert w.frame_spin.value() == 51 and w.current_frame == 51
    qtbot.keyClick(w.frame_spin, K.Key_Down)
    assert w.current_frame == 50


def test_combo_boxes_keep_their_arrows_home_and_end(qtbot, make_window, video_copy):
    w = _ready(qtbot, make_window, video_copy)
    combo = w.target_controls["tool"].tracker
    _focus(qtbot, combo)
    combo.setCurrentIndex(0)
    qtbot.keyClick(combo, K.Key_Down)
    assert combo.currentIndex() == 1 and w.current_frame == 50
    assert w.session.config("tool").tracker == combo.currentText()  # the choice is made
    qtbot.keyClick(combo, K.Key_End)
    assert combo.currentIndex() == combo.count() - 1 and w.current_frame == 50
    qtbot.keyClick(combo, K.Key_Home)
    assert combo.currentIndex() == 0 and w.current_frame == 50
    qtbot.keyClick(combo, K.Key_Up)
    assert w.current_frame == 50
    units = w.units_combo
    _focus(qtbot, units)
    qtbot.keyClick(units, K.Key_Down)
    assert units.currentText() == "pupil" and w.current_frame == 50


def test_space_presses_the_focused_button_or_check_box(qtbot, make_window, video_copy):
    w = _ready(qtbot, make_window, video_copy)
    box = w.target_controls["pupil"].reflections
    _focus(qtbot, box)
    before = box.isChecked()
    qtbot.keyClick(box, K.Key_Space)
    assert box.isChecked() is not before and not w.playing
    assert w.session.config("pupil").reflections is box.isChecked()
    clicks = []
    w.track_button.clicked.connect(lambda: clicks.append(1))
    _focus(qtbot, w.track_button)
    qtbot.keyClick(w.track_button, K.Key_Space)
    assert clicks == [1] and not w.playing
    assert w.last_message.startswith("nothing tracked")  # Track ran: no boxes yet


def test_the_shortcuts_still_work_on_the_video_timeline_and_plots(qtbot, make_window, video_copy):
    w = _ready(qtbot, make_window, video_copy)
    for widget in (w.frame_view, w.timeline, w.plots):
        w.seek(50)
        _focus(qtbot, widget)
        qtbot.keyClick(widget, K.Key_Up)
        assert w.current_frame == 75, widget
        qtbot.keyClick(widget, K.Key_Down)
        qtbot.keyClick(widget, K.Key_Right)
        assert w.current_frame == 51, widget
        qtbot.keyClick(widget, K.Key_End)
        assert w.current_frame == w.frame_count - 1, widget
        qtbot.keyClick(widget, K.Key_Home)
        assert w.current_frame == 0, widget
        qtbot.keyClick(widget, K.Key_Space)
        assert w.playing, widget
        qtbot.keyClick(widget, K.Key_Space)
        assert not w.playing, widget
    # a click on the timeline takes the focus from a spin box: the arrows seek again
    _focus(qtbot, w.diameter_spin)
    qtbot.mouseClick(w.timeline, QtCore.Qt.MouseButton.LeftButton, pos=w.timeline.rect().center())
    assert QtWidgets.QApplication.focusWidget() is w.timeline
    at = w.current_frame
    qtbot.keyClick(w.timeline, K.Key_Up)
    assert w.current_frame == at + 25
    # the menus keep their entries and shortcut texts
    table = dict((text, keys) for keys, text in w.shortcut_table())
    assert table["Play / pause"] == "Space"
    assert table["Forward 1 second"] == "Up" and table["Back 1 second"] == "Down"
    assert table["First frame"] == "Home" and table["Last frame"] == "End"
    assert table["Next frame"] == "Right"


def test_which_keys_an_input_widget_takes(qtbot):
    from surgpath.gui.window_menus import input_widget_takes_key

    none, shift = QtCore.Qt.KeyboardModifier.NoModifier, QtCore.Qt.KeyboardModifier.ShiftModifier
    keypad = QtCore.Qt.KeyboardModifier.KeypadModifier
    spin, combo, check = QtWidgets.QSpinBox(), QtWidgets.QComboBox(), QtWidgets.QCheckBox()
    assert input_widget_takes_key(spin, K.Key_Up, none)
    assert input_widget_takes_key(spin, K.Key_Down, keypad)  # the keypad's arrows too
    assert not input_widget_takes_key(spin, K.Key_Up, shift)
    assert input_widget_takes_key(combo, K.Key_Space, none)
    assert not input_widget_takes_key(combo, K.Key_Right, none)  # a combo box has no use
    assert input_widget_takes_key(check, K.Key_Space, none)
    assert not input_widget_takes_key(check, K.Key_Up, none)
    assert not input_widget_takes_key(QtWidgets.QLabel(), K.Key_Space, none)
    assert not input_widget_takes_key(None, K.Key_Space, none)
    spin.setEnabled(False)
    assert not input_widget_takes_key(spin, K.Key_Up, none)
