"""The menus, actions and keyboard shortcuts of the main window, and the Help dialogs."""

from __future__ import annotations

from typing import Any

from PySide6 import QtCore, QtGui, QtWidgets

from surgpath.gui.target_panel import TARGET_KEYS, TARGETS

_Key = QtCore.Qt.Key
#: The bare keys (no modifier) that a focused input widget uses itself, by kind of widget:
#: the window's one-key shortcuts (Space, the arrows, Home, End) give way to them there.
#: Line edits and the text of spin boxes claim their typing and cursor keys themselves.
INPUT_WIDGET_KEYS: tuple[tuple[type[QtWidgets.QWidget], frozenset[int]], ...] = (
    # step the value
    (QtWidgets.QAbstractSpinBox, frozenset({_Key.Key_Up, _Key.Key_Down})),
    # choose another item, open the list
    (
        QtWidgets.QComboBox,
        frozenset({_Key.Key_Up, _Key.Key_Down, _Key.Key_Home, _Key.Key_End, _Key.Key_Space}),
    ),
    # press the button, toggle the check box
    (QtWidgets.QAbstractButton, frozenset({_Key.Key_Space})),
    (QtWidgets.QLineEdit, frozenset({_Key.Key_Space, _Key.Key_Home, _Key.Key_End})),
)


def input_widget_takes_key(
    widget: QtWidgets.QWidget | None, key: int, modifiers: QtCore.Qt.KeyboardModifier
) -> bool:
    """Whether a key pressed in ``widget`` is the widget's own, not a window shortcut's.

    True for the keys :data:`INPUT_WIDGET_KEYS` gives its kind of widget (a spin box's
    Up and Down, a combo box's arrows, Home, End and Space, a button's or check box's
    Space), pressed without a modifier (the keypad's are the same keys), on a widget that
    is enabled. Everywhere else (the video, the timeline, the plots) the shortcuts work.

    Parameters
    ----------
    widget : QWidget or None
        The widget with the keyboard focus.
    key : int
        The ``Qt.Key`` pressed.
    modifiers : Qt.KeyboardModifier
        The modifiers held.

    Returns
    -------
    bool
        True when the key should go to ``widget``.
    """
    if widget is None or not widget.isEnabled():
        return False
    mods = QtCore.Qt.KeyboardModifier(modifiers) & ~QtCore.Qt.KeyboardModifier.KeypadModifier
    if mods != QtCore.Qt.KeyboardModifier.NoModifier:
        return False
    return any(isinstance(widget, kind) and key in keys for kind, keys in INPUT_WIDGET_KEYS)


class MenusMixin:
    """Menus and shortcuts (mixed into :class:`~surgpath.gui.main_window.MainWindow`)."""

    def event(self, event: QtCore.QEvent) -> bool:
        """Let a focused input widget keep the keys it uses (Qt override).

        Before a key triggers a shortcut, Qt offers it to the focused widget as a
        ``ShortcutOverride`` event, which reaches the window when the widget does not
        claim it. The window claims it for the widget when
        :func:`input_widget_takes_key` says the widget uses the key, so Up in a spin box
        steps its value and Space toggles a check box, instead of seeking or playing.

        Parameters
        ----------
        event : QEvent
            Any event of the window.

        Returns
        -------
        bool
            Whether the event was handled.
        """
        if event.type() == QtCore.QEvent.Type.ShortcutOverride:
            focus = QtWidgets.QApplication.focusWidget()
            if (
                focus is not None
                and focus.window() is self
                and input_widget_takes_key(focus, event.key(), event.modifiers())
            ):
                event.accept()  # the key press goes to the focused widget
                return True
        return super().event(event)  # type: ignore[misc]

    def _action(
        self,
        menu: QtWidgets.QMenu,
        text: str,
        slot: Any,
        shortcut: str | QtGui.QKeySequence | list[Any] | None = None,
        tip: str = "",
    ) -> QtGui.QAction:
        act = QtGui.QAction(text, self)
        if shortcut is not None:
            keys = shortcut if isinstance(shortcut, list) else [shortcut]
            act.setShortcuts([QtGui.QKeySequence(k) for k in keys])
        act.setShortcutContext(QtCore.Qt.ShortcutContext.WindowShortcut)
        if tip:
            act.setStatusTip(tip)
        act.triggered.connect(lambda checked=False: slot())
        menu.addAction(act)
        self.addAction(act)
        return act

    def _build_actions(self) -> None:
        bar = self.menuBar()
        m = bar.addMenu("&File")
        self.act_open = self._action(
            m, "&Open video…", self._choose_video, QtGui.QKeySequence.StandardKey.Open
        )
        self.recent_menu = m.addMenu("Open &recent")
        self.recent_menu.aboutToShow.connect(self._fill_recent)
        self._fill_recent()
        self.act_open_session = self._action(
            m, "Open &session…", self._choose_session, "Ctrl+Shift+O"
        )
        self.act_save_session = self._action(
            m, "Save session &as…", self._save_session_as, "Ctrl+Shift+S"
        )
        m.addSeparator()
        self.act_export = self._action(
            m,
            "&Export trajectory CSV…",
            self._choose_export,
            "Ctrl+E",
            "the same CSV as `surgpath track` writes for these boxes",
        )
        self.act_screenshot = self._action(
            m, "Save screens&hot…", self._choose_screenshot, "Ctrl+Shift+P"
        )
        m.addSeparator()
        self._action(m, "&Quit", self.close, QtGui.QKeySequence.StandardKey.Quit)

        m = bar.addMenu("&Edit")
        self.act_undo = self._action(m, "&Undo", self.undo, QtGui.QKeySequence.StandardKey.Undo)
        self.act_redo = self._action(m, "&Redo", self.redo, ["Ctrl+Shift+Z", "Ctrl+Y"])
        m.addSeparator()
        self.act_draw = {
            t: self._action(m, f"Draw {t} box", lambda t=t: self.begin_draw(t), TARGET_KEYS[t])
            for t in TARGETS
        }
        self.act_clear_tool = self._action(
            m, "Clear tool box at this frame", lambda: self.clear_box("tool"), "Shift+Del"
        )
        self.act_interp = self._action(
            m,
            "&Interpolate gaps",
            self.interpolate_gaps,
            "I",
            "fill lost frames between two good boxes linearly",
        )

        m = bar.addMenu("&Playback")
        self.act_play = self._action(m, "Play / pause", self.toggle_play, "Space")
        self._action(m, "Next frame", lambda: self.step(1), "Right")
        self._action(m, "Previous frame", lambda: self.step(-1), "Left")
        self._action(m, "Forward 10 frames", lambda: self.step(10), "Shift+Right")
        self._action(m, "Back 10 frames", lambda: self.step(-10), "Shift+Left")
        self._action(m, "Forward 1 second", lambda: self.step(round(self.fps)), "Up")
        self._action(m, "Back 1 second", lambda: self.step(-round(self.fps)), "Down")
        self._action(m, "First frame", lambda: self.seek(0), "Home")
        self._action(m, "Last frame", lambda: self.seek(self.frame_count - 1), "End")
        self._action(m, "Next manual box", lambda: self.jump_manual(1), "]")
        self._action(m, "Previous manual box", lambda: self.jump_manual(-1), "[")

        m = bar.addMenu("&View")
        self._action(m, "Zoom in", lambda: self.frame_view.zoom_by(1.25), ["+", "="])
        self._action(m, "Zoom out", lambda: self.frame_view.zoom_by(0.8), "-")
        self._action(m, "Fit frame", self.frame_view.fit, "0")
        self.act_masks = self._action(m, "Toggle reflection masks", self._toggle_all_masks, "M")

        m = bar.addMenu("&Tracking")
        self.act_track = self._action(m, "&Track forward", lambda: self.start_tracking(), "Ctrl+T")
        self.act_cancel = self._action(m, "&Cancel tracking", self.cancel_tracking, "Esc")

        m = bar.addMenu("&Skill")
        self._action(m, "Choose &model folder…", self._choose_model)
        self._action(m, "&Assess tracked path", self.assess, "Ctrl+A")
        self.act_choose_expert = self._action(m, "Choose &expert path…", self._choose_expert)
        self.act_load_suggested = self._action(
            m, "&Load suggested path…", self._choose_suggested, "Ctrl+L"
        )
        self._action(
            m,
            "&Compute suggested path",
            lambda: self.compute_suggested(self.skill_panel.ratio.value()),
            "Ctrl+G",
        )
        self._action(m, "Save suggestion &report…", self._choose_suggestion_report)

        m = bar.addMenu("&Help")
        self._action(
            m,
            "&Keyboard shortcuts",
            self.show_shortcuts,
            QtGui.QKeySequence.StandardKey.HelpContents,
        )
        self._action(m, "&About", self._about)

    def shortcut_table(self) -> list[tuple[str, str]]:
        """List ``(keys, action)`` for every action with a shortcut (what Help lists).

        Returns
        -------
        list of (str, str)
            The keys in the platform's notation (several comma-separated) and the action's
            text without its ``&`` mnemonic and trailing ellipsis, in the window's action
            order.
        """
        rows = []
        for act in self.actions():
            keys = ", ".join(
                s.toString(QtGui.QKeySequence.SequenceFormat.NativeText) for s in act.shortcuts()
            )
            if keys:
                rows.append((keys, act.text().replace("&", "").rstrip("…")))
        return rows

    def show_shortcuts(self) -> QtWidgets.QDialog:
        """Open the keyboard shortcut list (Help menu), a non-blocking dialog.

        Returns
        -------
        QDialog
            The dialog, open; it is deleted when closed.
        """
        dlg = QtWidgets.QDialog(self)
        dlg.setWindowTitle("Keyboard shortcuts")
        table = QtWidgets.QTableWidget(0, 2, dlg)
        table.setHorizontalHeaderLabels(["keys", "action"])
        for keys, text in self.shortcut_table():
            r = table.rowCount()
            table.insertRow(r)
            table.setItem(r, 0, QtWidgets.QTableWidgetItem(keys))
            table.setItem(r, 1, QtWidgets.QTableWidgetItem(text))
        table.resizeColumnsToContents()
        table.horizontalHeader().setStretchLastSection(True)
        lay = QtWidgets.QVBoxLayout(dlg)
        lay.addWidget(
            QtWidgets.QLabel(
                "Mouse: wheel zooms, drag pans; after P or T, drag draws that box. "
                "Click or drag the timeline to seek.\nIn a number box, a list or on a "
                "button, Space and the arrows are that control's (Up steps a number); "
                "click the video or the timeline to use them as shortcuts again."
            )
        )
        lay.addWidget(table)
        dlg.resize(520, 600)
        dlg.setAttribute(QtCore.Qt.WidgetAttribute.WA_DeleteOnClose)
        dlg.open()
        return dlg

    def _about(self) -> None:
        from surgpath import __version__

        self._message(
            "About surgpath",
            f"surgpath {__version__}: tracking, skill assessment and suggested expert "
            "paths for surgical skill transfer.",
            QtWidgets.QMessageBox.Icon.Information,
        )
