"""Windows, augmentation and subject-wise splits."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from surgpath.data.synthetic import generate_dataset
from surgpath.data.windows import (
    LeakError,
    Split,
    assert_no_leak,
    axis_groups,
    build_windows,
    channel_permutations,
    kfold_splits,
    loso_splits,
    louo_splits,
    make_windows,
    permute_channels,
    random_crop,
    random_windows,
)
from surgpath.errors import SurgpathInputError
from surgpath.trajectory import Trajectory


def _ramp(n: int, channels=("x", "y"), offset: float = 0.0) -> Trajectory:
    data = offset + np.arange(n * len(channels), dtype=float).reshape(n, len(channels))
    return Trajectory(data, channels, rate=10.0)


@pytest.fixture(scope="module")
def trials() -> list[Trajectory]:
    return generate_dataset(24, seed=3, n_subjects=6)


# ---------------------------------------------------------------- windows
@pytest.mark.parametrize(
    ("n", "length", "stride", "starts"),
    [
        (10, 4, 3, [0, 3, 6]),
        (10, 10, 1, [0]),
        (9, 10, 1, []),
        (12, 4, 4, [0, 4, 8]),
        (7, 2, 5, [0, 5]),
    ],
)
def test_window_counts_and_starts_by_hand(n, length, stride, starts):
    w, s = make_windows(_ramp(n), length, stride, center=False)
    assert s.tolist() == starts
    assert w.shape == (len(starts), 2, length) and w.dtype == np.float32
    data = _ramp(n).data
    for k, st in enumerate(starts):
        np.testing.assert_array_equal(w[k], data[st : st + length].T)


def test_centring_removes_each_window_mean_of_positions_only():
    rng = np.random.default_rng(0)
    data = rng.normal(size=(50, 3)) + np.array([10.0, -5.0, 3.0])
    t = Trajectory(data, ("x", "y", "vx"), rate=30.0)
    w, s = make_windows(t, 8, 5)
    np.testing.assert_allclose(w[:, :2, :].mean(axis=2), 0.0, atol=1e-5)
    for k, st in enumerate(s):  # velocity is not translation invariant: left alone
        np.testing.assert_allclose(w[k, 2], data[st : st + 8, 2], rtol=1e-6)
        np.testing.assert_allclose(
            w[k, 0], data[st : st + 8, 0] - data[st : st + 8, 0].mean(), atol=1e-5
        )
    w2, _ = make_windows(t, 8, 5, center=["vx"])
    np.testing.assert_allclose(w2[:, 2].mean(axis=1), 0.0, atol=1e-5)
    np.testing.assert_allclose(w2[0, 0], data[:8, 0], rtol=1e-6)


def test_channel_selection_and_errors():
    t = _ramp(20, ("x", "y", "z"))
    w, _ = make_windows(t, 5, 5, channels=["z", "x"], center=False)
    np.testing.assert_array_equal(w[0, 0], t.data[:5, 2])
    with pytest.raises(SurgpathInputError):
        make_windows(t, 5, 5, channels=["q"])
    with pytest.raises(SurgpathInputError):
        make_windows(t, 0, 1)
    bad = t.replace(data=np.where(np.arange(60).reshape(20, 3) == 7, np.nan, t.data))
    with pytest.raises(SurgpathInputError):
        make_windows(bad, 5, 5)


def test_build_windows_labels_trials_and_subset():
    trajs = [_ramp(10), _ramp(3), _ramp(13, offset=100.0)]
    ws = build_windows(trajs, [1, 0, 0], length=4, stride=3, center=False)
    # 10 samples -> starts 0,3,6 ; 3 samples -> none ; 13 samples -> 0,3,6,9
    assert len(ws) == 7 and ws.x.shape == (7, 2, 4)
    assert ws.trial.tolist() == [0, 0, 0, 2, 2, 2, 2]
    assert ws.y.tolist() == [1, 1, 1, 0, 0, 0, 0]
    assert ws.start.tolist() == [0, 3, 6, 0, 3, 6, 9]
    np.testing.assert_array_equal(ws.x[3], trajs[2].data[0:4].T)
    sub = ws.subset([2])
    assert len(sub) == 4 and set(sub.trial.tolist()) == {2}
    with pytest.raises(SurgpathInputError):
        build_windows(trajs, [1, 0], 4, 3)
    with pytest.raises(SurgpathInputError):
        build_windows([_ramp(3)], [1], 4, 3)


def test_random_windows_and_crop_are_slices():
    t = _ramp(40)
    rng = np.random.default_rng(1)
    w, s = random_windows(t, 6, 20, rng, center=False)
    for k, st in enumerate(s):
        np.testing.assert_array_equal(w[k], t.data[st : st + 6].T)
    c, off = random_crop(w, 4, rng, return_offsets=True)
    assert c.shape == (20, 2, 4)
    for k, o in enumerate(off):
        np.testing.assert_array_equal(c[k], w[k][:, o : o + 4])
    assert set(off.tolist()) == {0, 1, 2}  # every offset drawn over 20 windows
    with pytest.raises(SurgpathInputError):
        random_crop(w, 7, rng)


# ---------------------------------------------------------------- permutations
def test_xy_permutation_swaps_or_keeps():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(200, 2, 16)).astype(np.float32)
    out, which = permute_channels(x, rng, return_index=True)
    assert out.dtype == x.dtype and out.shape == x.shape
    np.testing.assert_array_equal(out[which == 0], x[which == 0])
    np.testing.assert_array_equal(out[which == 1], x[which == 1][:, ::-1])
    assert 60 < (which == 1).sum() < 140  # both drawn, about half each


def test_xyz_all_six_permutations_and_two_arms_consistent():
    perms = channel_permutations(["x", "y", "z"])
    assert sorted(map(tuple, perms.tolist())) == sorted(itertools.permutations(range(3)))
    chans = ["left_x", "left_y", "left_z", "right_x", "right_y", "right_z", "speed"]
    perms = channel_permutations(chans)
    assert perms.shape == (6, 7)
    for p in perms:
        left, right = p[:3], p[3:6] - 3
        np.testing.assert_array_equal(left, right)  # the same axis permutation in both arms
        assert sorted(p[:3]) == [0, 1, 2] and p[6] == 6  # within an arm; speed stays
    rng = np.random.default_rng(2)
    x = rng.normal(size=(300, 7, 5))
    out, which = permute_channels(x, rng, channels=chans, return_index=True)
    assert set(which.tolist()) == set(range(6))
    for k in range(0, 300, 37):
        np.testing.assert_array_equal(out[k], x[k][perms[which[k]]])
    # velocity channels follow the positions
    vel = channel_permutations(["x", "y", "vx", "vy"])
    assert vel.tolist() == [[0, 1, 2, 3], [1, 0, 3, 2]]
    assert axis_groups(["x", "y", "speed"]) == {"": {"x": 0, "y": 1}}
    with pytest.raises(SurgpathInputError):
        channel_permutations(["x", "y", "vx", "vy", "vz"])


# ---------------------------------------------------------------- splits
def test_louo_leaves_each_subject_out_exactly_once(trials):
    splits = louo_splits(trials)
    subjects = sorted({t.subject for t in trials})
    assert [s.test_subjects for s in splits] == [(s,) for s in subjects]
    covered = np.concatenate([s.test for s in splits])
    assert sorted(covered.tolist()) == list(range(len(trials)))
    for s in splits:
        assert_no_leak(s, trials)
        assert {trials[i].subject for i in s.test} == set(s.test_subjects)
        assert len(s.train) + len(s.test) == len(trials)


def test_loso_leaves_each_super_trial_out(trials):
    splits = loso_splits(trials)
    numbers = sorted({t.meta["trial_number"] for t in trials})
    assert [s.test_trials for s in splits] == [(n,) for n in numbers]
    for s in splits:
        assert_no_leak(s, trials)
        assert {trials[i].meta["trial_number"] for i in s.test} == set(s.test_trials)
        # every subject is on both sides under LOSO: that is the protocol
        assert {trials[i].subject for i in s.train} == {t.subject for t in trials}


def test_subject_kfold_is_seeded_balanced_and_leak_free(trials):
    splits = kfold_splits(trials, k=3, seed=0)
    assert len(splits) == 3
    held = [set(s.test_subjects) for s in splits]
    assert sorted(itertools.chain.from_iterable(held)) == sorted({t.subject for t in trials})
    assert all(len(h) == 2 for h in held)  # 6 subjects over 3 folds
    for s in splits:
        assert_no_leak(s, trials)
        labels = {trials[i].label for i in s.test}
        assert labels == {"expert", "novice"}  # stratified: 3 + 3 subjects, one of each
    again = kfold_splits(trials, k=3, seed=0)
    assert [a.test.tolist() for a in again] == [s.test.tolist() for s in splits]
    others = {
        tuple(map(tuple, (x.test_subjects for x in kfold_splits(trials, 3, seed=s))))
        for s in range(6)
    }
    assert len(others) > 1  # the seed changes the assignment
    with pytest.raises(SurgpathInputError):
        kfold_splits(trials, k=7)


def test_assert_no_leak_catches_leaks(trials):
    n = len(trials)
    first = [i for i, t in enumerate(trials) if t.subject == trials[0].subject]
    with pytest.raises(LeakError, match="trial indices"):
        assert_no_leak(Split("bad", np.arange(n), np.array([0])), trials)
    # a subject on both sides of a subject-wise split
    train = np.array([i for i in range(n) if i != first[0]])
    with pytest.raises(LeakError, match="subjects"):
        assert_no_leak(Split("bad", train, np.array([first[0]]), protocol="louo"), trials)
    # a super-trial number on both sides of a LOSO split
    ones = [i for i, t in enumerate(trials) if t.meta["trial_number"] == 1]
    train = np.array([i for i in range(n) if i != ones[0]])
    with pytest.raises(LeakError, match="trial numbers"):
        assert_no_leak(Split("bad", train, np.array([ones[0]]), protocol="loso"), trials)
    with pytest.raises(LeakError, match="empty"):
        assert_no_leak(Split("bad", np.arange(n), np.array([], dtype=int)), trials)


def test_splits_need_subjects_and_trial_numbers():
    anon = [_ramp(10), _ramp(10)]
    with pytest.raises(SurgpathInputError):
        louo_splits(anon)
    with pytest.raises(SurgpathInputError):
        loso_splits(anon)
