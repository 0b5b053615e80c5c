"""The desktop tool imports the kinematics' filters in the background once its window shows.

They were imported on first use, so the first video opened waited 1-2 s for
``scipy.signal``. Oracle: ``sys.modules`` of a fresh interpreter.
"""

from __future__ import annotations

import subprocess
import sys


def test_the_filters_are_imported_in_a_background_thread():
    code = (
        "import sys, threading\n"
        "from surgpath.gui.app import WARM_MODULES, warm_imports\n"
        "assert 'scipy.signal' not in sys.modules, 'imported already'\n"
        "t = warm_imports()\n"
        "assert t is not threading.main_thread() and not t.daemon\n"
        "t.join(120)\n"
        "assert all(m in sys.modules for m in WARM_MODULES)\n"
        "print('ok')\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "ok"


def test_a_module_that_is_not_there_is_left_to_the_window():
    from surgpath.gui.app import warm_imports

    thread = warm_imports(("surgpath_no_such_module",))
    thread.join(30)
    assert not thread.is_alive()
