"""A model or reference folder whose place cannot be written is refused before any work.

Before, ``train``, ``train-judge`` and ``reference`` into a read-only folder ran the whole
training and then failed naming a hidden temporary file (``ro/.m.bwpdqpby.tmp: Operation
not permitted``), where the other commands refused at once. Oracle: the folder's
writability as ``os.access`` reports it (patched: root may write into a chmod-ed folder).
"""

from __future__ import annotations

import os

import pytest

from surgpath.cli import main
from surgpath.errors import SurgpathInputError
from surgpath.io_utils import check_replaceable


@pytest.fixture
def read_only(tmp_path, monkeypatch):
    ro = tmp_path / "ro"
    ro.mkdir()
    real = os.access

    def access(path, mode, *a, **k):
        if os.path.realpath(path) == str(ro.resolve()) and mode & os.W_OK:
            return False
        return real(path, mode, *a, **k)

    monkeypatch.setattr(os, "access", access)
    return ro


def test_a_new_model_folder_in_a_read_only_folder_is_refused_at_once(read_only):
    with pytest.raises(SurgpathInputError, match="the folder is not writable"):
        check_replaceable(read_only / "m", "config.json", "skill model")


def test_train_into_a_read_only_folder_does_no_work(read_only, tmp_path, capsys):
    data = tmp_path / "d"
    assert main(["synth", "trajectories", str(data), "--n", "4", "--subjects", "2"]) == 0
    capsys.readouterr()
    argv = [
        "train",
        str(data),
        "--protocol",
        "none",
        "--epochs",
        "1",
        "--out",
        str(read_only / "m"),
    ]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "ro: cannot write here: the folder is not writable" in err
    assert ".tmp" not in err and "epoch" not in err.lower()
    assert list(read_only.iterdir()) == []
