"""``suggest`` and ``stream`` refuse bad settings in the words of their options.

Before, they named the library's fields ("evenness_weight must be ...", "online span 0 is
shorter ...", "ratio b/a must be ..."), which no option of theirs is called; and
``suggest --ratio 0`` said the skill loss "fell by -2 %" and advised a larger ratio.
"""

from __future__ import annotations

import pytest

from surgpath.cli import main


@pytest.mark.parametrize(
    ("extra", "said"),
    [
        (["--evenness-weight", "-1"], "--evenness-weight must be a finite number >= 0"),
        (["--length-budget", "nan"], "--length-budget must be"),
        (
            ["--reversal-to-expert"],
            "--reversal-to-expert shapes the reversal prior: set --reversal-weight > 0",
        ),
        (["--ratio", "-1"], "--ratio (b/a) must be a number from 0"),
    ],
)
def test_suggest_names_its_options(stream_files, tmp_path, capsys, extra, said):
    argv = ["suggest", str(stream_files["model"]), "--novice", str(stream_files["novice"])]
    argv += ["--expert", str(stream_files["expert"]), "--out", str(tmp_path / "o.csv")]
    assert main([*argv, *extra]) == 2
    err = capsys.readouterr().err
    assert said in err and "_weight" not in err.split(":", 2)[-1].split("(")[0], err


@pytest.mark.parametrize(
    ("extra", "said"),
    [(["--span", "0"], "--span 0 is shorter"), (["--ratio", "-1"], "--ratio must be")],
)
def test_stream_names_its_options(stream_files, tmp_path, capsys, extra, said):
    argv = ["stream", str(stream_files["model"]), "--novice", str(stream_files["novice"])]
    argv += ["--expert", str(stream_files["expert"]), "--out", str(tmp_path / "s.jsonl")]
    assert main([*argv, *extra]) == 2
    assert said in capsys.readouterr().err


def test_suggest_at_ratio_0_says_the_skill_loss_has_no_weight(stream_files, tmp_path, capsys):
    argv = ["suggest", str(stream_files["model"]), "--novice", str(stream_files["novice"])]
    argv += ["--expert", str(stream_files["expert"]), "--out", str(tmp_path / "o.csv")]
    assert main([*argv, "--ratio", "0", "--steps", "5"]) == 0
    out = capsys.readouterr().out
    assert "at b/a = 0 the skill loss has no weight" in out
    assert "fell by -" not in out and "try a larger --ratio" not in out
