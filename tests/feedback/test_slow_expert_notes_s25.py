"""An expert or a trial below the model's rate is said to have been resampled up to it.

Before, a 25 Hz novice got a note (the band 12.5-15 Hz it lacks is read by the 30 Hz
guide), but a 25 Hz expert got none, though the reference's statistics there are then the
resampling's (the QA pass measured the guide's score of the suggestion falling 28.7 %), and
``assess`` never said it resampled. Oracle: the Nyquist frequencies of the two rates.
"""

from __future__ import annotations

from surgpath.cli import main
from surgpath.data.resampling import resample_trajectory
from surgpath.trajectory import read_trajectory, write_trajectory


def _at(path, rate, out):
    return write_trajectory(resample_trajectory(read_trajectory(path), rate), out)


def test_reference_and_assess_note_a_path_below_the_model_s_rate(stream_files, tmp_path, capsys):
    e25 = _at(stream_files["expert"], 25.0, tmp_path / "E25.csv")
    argv = [
        "reference",
        str(stream_files["model"]),
        "--expert",
        str(e25),
        "--out",
        str(tmp_path / "r"),
    ]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "note: the expert E22, at 25 Hz, was resampled to 30 Hz" in err
    assert "no motion from 12.5 to 15 Hz, which the guide reads" in err
    n25 = _at(stream_files["novice"], 25.0, tmp_path / "N25.csv")
    assert main(["assess", str(stream_files["model"]), str(n25)]) == 0
    err = capsys.readouterr().err
    assert "note: the trajectory, at 25 Hz, was resampled to 30 Hz" in err
    assert main(["assess", str(stream_files["model"]), str(stream_files["novice"])]) == 0
    assert "resampled" not in capsys.readouterr().err  # at the model's rate: nothing to say
