"""A job reports exactly one outcome: a late cancel does not also announce 'cancelled'."""

from __future__ import annotations

import pytest

pytest.importorskip("PySide6")

from surgpath.gui.workers import Job, JobCancelled


def _outcomes(job: Job) -> list[str]:
    seen: list[str] = []
    job.succeeded.connect(lambda r: seen.append(f"succeeded:{r}"))
    job.cancelled.connect(lambda: seen.append("cancelled"))
    job.failed.connect(lambda m: seen.append("failed"))
    job.done.connect(lambda: seen.append("done"))
    return seen


def test_a_result_after_a_late_cancel_is_a_success_only(qapp):
    def work(progress, cancel):
        cancel.set()  # the user pressed Esc just as the last step finished
        return 7

    job = Job("late", work)
    seen = _outcomes(job)
    job.run()
    assert seen == ["succeeded:7", "done"]


def test_a_cancelled_function_is_cancelled_only(qapp):
    def work(progress, cancel):
        cancel.set()
        raise JobCancelled()

    job = Job("stopped", work)
    seen = _outcomes(job)
    job.run()
    assert seen == ["cancelled", "done"]
