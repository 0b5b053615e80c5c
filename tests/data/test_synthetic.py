"""The synthetic capsulorhexis generator: reproducibility, the physical story, the classes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import signal

from surgpath.cli import main
from surgpath.data.synthetic import (
    SynthParams,
    generate_dataset,
    generate_trial,
    minimum_jerk,
    to_pupil_units,
    tool_path_pixels,
)
from surgpath.errors import SurgpathInputError

# the project's own module: a plain import, so that a broken surgpath.metrics fails these
# tests instead of skipping them
from surgpath.metrics import compute_indicators
from surgpath.trajectory import Trajectory, read_dataset

# indicators the done-when names, and which way a novice differs (+1: larger, -1: smaller)
NOVICE_DIRECTION = {
    "tremor_power_ratio": +1,
    "sparc": -1,
    "ldlj": -1,
    "back_and_forth": +1,
    "sample_entropy": +1,
    "spectral_entropy": +1,
}
LOG_FEATURES = {"path_length", "tremor_power_ratio", "speed_energy", "submovements"}


@pytest.fixture(scope="module")
def dataset() -> list[Trajectory]:
    return generate_dataset(40, seed=0)


@pytest.fixture(scope="module")
def indicators(dataset):
    return [compute_indicators(t) for t in dataset]


def _is_expert(trajs) -> np.ndarray:
    return np.array([t.label == "expert" for t in trajs])


def _auc(pos: np.ndarray, neg: np.ndarray) -> float:
    """P(a random ``pos`` value > a random ``neg`` value), ties half (Mann-Whitney)."""
    diff = pos[:, None] - neg[None, :]
    return float(np.mean(diff > 0) + 0.5 * np.mean(diff == 0))


def _tear_mask(t: Trajectory) -> np.ndarray:
    mask = np.zeros(t.n_samples, dtype=bool)
    for ph in t.meta["phases"]:
        if ph["phase"].startswith("tear"):
            mask |= (t.times >= ph["start_s"]) & (t.times < ph["end_s"])
    return mask


# ---------------------------------------------------------------- reproducibility
def test_same_seed_same_data_different_seed_different():
    a = generate_trial(0.3, seed=11)
    b = generate_trial(0.3, seed=11)
    c = generate_trial(0.3, seed=12)
    np.testing.assert_array_equal(a.data, b.data)
    assert a.meta == b.meta
    assert a.n_samples != c.n_samples or not np.allclose(a.data, c.data)
    d1, d2 = generate_dataset(6, seed=5, n_subjects=3), generate_dataset(6, seed=5, n_subjects=3)
    for x, y in zip(d1, d2, strict=True):
        np.testing.assert_array_equal(x.data, y.data)
    d3 = generate_dataset(6, seed=6, n_subjects=3)
    assert any(x.n_samples != y.n_samples for x, y in zip(d1, d3, strict=True))


def test_rate_changes_sampling_not_the_movement():
    """The motion plan does not depend on the rate: 25 Hz and 30 Hz sample the same trial."""
    a = generate_trial(0.6, seed=4, rate=30.0)
    b = generate_trial(0.6, seed=4, rate=25.0)
    assert a.rate == 30.0 and b.rate == 25.0
    assert abs(a.duration - b.duration) <= 1 / 25.0 + 1e-9
    t = b.times
    ax = np.column_stack([np.interp(t, a.times, a.data[:, k]) for k in range(2)])
    # the two differ only by their tremor/noise draws and the sampling (~0.1 mm at most)
    assert np.sqrt(np.mean(np.sum((ax - b.data) ** 2, axis=1))) < 0.15


def test_dataset_subjects_labels_and_trial_numbers(dataset):
    subjects = sorted({t.subject for t in dataset})
    assert len(subjects) == 8 and len(dataset) == 40
    assert len({t.trial_id for t in dataset}) == 40
    for s in subjects:
        trials = [t for t in dataset if t.subject == s]
        assert sorted(t.meta["trial_number"] for t in trials) == [1, 2, 3, 4, 5]
        skills = {t.meta["skill"] for t in trials}
        assert len(skills) == 1  # a surgeon has one skill level
        skill = skills.pop()
        assert {t.label for t in trials} == {"expert" if skill > 0.5 else "novice"}
        assert len({t.meta["direction"] for t in trials}) == 1
    assert sum(t.label == "expert" for t in dataset) == 20
    for t in dataset:
        assert t.channels == ("x", "y") and t.units == "mm" and t.rate == 30.0
        assert 7.0 <= t.meta["pupil_diameter_mm"] <= 8.0
        assert t.task == "capsulorhexis" and t.meta["source"] == "synthetic"
        assert 1.0 <= t.score <= 5.0


# ---------------------------------------------------------------- physical story
def test_minimum_jerk_profile():
    tau = np.linspace(0, 1, 1001)
    s = minimum_jerk(tau)
    assert s[0] == 0.0 and s[-1] == 1.0 and s[500] == pytest.approx(0.5)
    v = np.gradient(s, tau)
    assert v[0] == pytest.approx(0.0, abs=1e-2) and v[-1] == pytest.approx(0.0, abs=1e-2)
    assert v.max() == pytest.approx(1.875, rel=1e-3)  # peak speed of min-jerk: 15/8
    np.testing.assert_array_equal(minimum_jerk(np.array([-1.0, 2.0])), [0.0, 1.0])


def test_tear_runs_around_a_centred_5_to_6_mm_circle(dataset):
    radii = []
    for t in dataset:
        xy = t.data[_tear_mask(t)]
        # algebraic (Kasa) circle fit: x^2 + y^2 = 2 a x + 2 b y + c
        a_mat = np.column_stack([2 * xy, np.ones(len(xy))])
        (a, b, c), *_ = np.linalg.lstsq(a_mat, np.sum(xy**2, axis=1), rcond=None)
        assert np.hypot(a, b) < 0.7, t.trial_id  # centred in the pupil
        radius = np.sqrt(c + a * a + b * b)
        assert 2.35 < radius < 3.15, t.trial_id
        radii.append(np.mean(np.linalg.norm(xy, axis=1)))
        # angle covered: the whole circle (unwrapped around the fitted centre)
        theta = np.unwrap(np.arctan2(xy[:, 1] - b, xy[:, 0] - a))
        assert abs(theta[-1] - theta[0]) > np.radians(330), t.trial_id
        # the tool stays inside the pupil
        assert np.linalg.norm(t.data, axis=1).max() < t.meta["pupil_diameter_mm"] / 2
    assert 2.5 <= float(np.median(radii)) <= 3.0


def test_tremor_peak_is_8_to_12_hz_and_tens_of_microns(dataset):
    from surgpath.metrics import lowpass

    rms = {"expert": [], "novice": []}
    for t in dataset:
        f, p = signal.welch(t.data - t.data.mean(axis=0), fs=t.rate, nperseg=256, axis=0)
        p = p.sum(axis=1)
        high = f >= 4.0  # above voluntary motion
        assert 8.0 <= f[high][np.argmax(p[high])] <= 12.0, t.trial_id
        resid = t.data - lowpass(t.data, t.rate, 5.0)
        rms[t.label].append(float(np.sqrt(np.mean(resid**2))) * 1000.0)
    assert 5.0 < np.median(rms["expert"]) < 30.0  # microns, per axis
    assert np.median(rms["novice"]) > np.median(rms["expert"])


def test_novices_move_longer_with_more_submovements_and_durations_vary(dataset):
    dur = np.array([t.duration for t in dataset])
    subs = np.array([t.meta["n_submovements"] for t in dataset])
    expert = _is_expert(dataset)
    assert dur.min() >= 15.0 and dur.max() <= 80.0 and dur.max() - dur.min() > 20.0
    assert np.median(dur[~expert]) > np.median(dur[expert])
    assert np.median(subs[~expert]) > np.median(subs[expert])
    assert all(4 <= t.meta["n_segments"] <= 8 for t in dataset)


def test_the_realised_plan_is_recorded_and_consistent(dataset):
    """``meta["plan"]`` counts what the motion holds: each overshoot is a pair of tear
    moves, each hesitation a pause before a pull, and the draws move with skill the way
    the parameters say (novices overshoot and hesitate more, blend less, wander more)."""
    expert = _is_expert(dataset)
    rows = []
    for t in dataset:
        plan, n_tear = t.meta["plan"], t.meta["n_tear_submovements"]
        pulls = n_tear - plan["n_overshoots"]  # an overshoot adds the move back
        assert 0 <= 2 * plan["n_overshoots"] <= n_tear
        assert 0 <= plan["n_hesitations"] <= pulls
        assert (plan["hesitation_s"] > 0) == (plan["n_hesitations"] > 0)
        assert 0.0 <= plan["mean_overlap"] <= 0.6 and plan["duration_log_sd"] > 0
        assert plan["n_flap_moves"] in (1, 2) and plan["mean_grasp_s"] > 0
        rows.append([plan["n_overshoots"] / pulls, plan["n_hesitations"] / pulls,
                     plan["mean_overlap"], plan["radius_wander_mm"]])  # fmt: skip
    r = np.array(rows)
    nov, exp = np.median(r[~expert], axis=0), np.median(r[expert], axis=0)
    assert nov[0] > exp[0] and nov[1] > exp[1] and nov[2] < exp[2] and nov[3] > exp[3]
    # the tear's pause time is at least the recorded hesitations (phases hold them)
    t = dataset[0]
    tear_s = sum(ph["end_s"] - ph["start_s"] for ph in t.meta["phases"] if "tear" in ph["phase"])
    assert tear_s > t.meta["plan"]["hesitation_s"]


# ---------------------------------------------------------------- the classes (done-when)
def test_novices_differ_in_the_expected_direction_with_overlap(dataset, indicators):
    expert = _is_expert(dataset)
    keys = list(indicators[0])
    for key in keys:
        v = np.array([ind[key] for ind in indicators])
        nov, exp = v[~expert], v[expert]
        # overlapping distributions in every single indicator
        assert nov.min() < exp.max() and exp.min() < nov.max(), key
        auc = _auc(nov, exp)
        assert 0.02 < auc < 0.98, (key, auc)
        if key in NOVICE_DIRECTION:
            worse = auc if NOVICE_DIRECTION[key] > 0 else 1.0 - auc
            assert 0.6 < worse < 0.97, (key, worse)
            med = np.median(nov) - np.median(exp)
            assert np.sign(med) == NOVICE_DIRECTION[key], key


def _features(indicators) -> np.ndarray:
    keys = list(indicators[0])
    return np.array(
        [[np.log1p(ind[k]) if k in LOG_FEATURES else ind[k] for k in keys] for ind in indicators]
    )


def _fit_logistic(x: np.ndarray, y: np.ndarray, lam: float) -> np.ndarray:
    """L2-regularised logistic regression by Newton's method (IRLS); bias unpenalised."""
    x1 = np.column_stack([np.ones(len(x)), x])
    w = np.zeros(x1.shape[1])
    pen = lam * np.diag(np.r_[0.0, np.ones(x.shape[1])])
    for _ in range(100):
        p = 1.0 / (1.0 + np.exp(-x1 @ w))
        grad = x1.T @ (p - y) + pen @ w
        hess = (x1 * (p * (1 - p))[:, None]).T @ x1 + pen + 1e-9 * np.eye(len(w))
        step = np.linalg.solve(hess, grad)
        w -= step
        if np.abs(step).max() < 1e-10:
            break
    return w


def _score(w: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.column_stack([np.ones(len(x)), x]) @ w


def test_one_indicator_cannot_separate_but_the_combination_is_learnable():
    """Logistic regression: one indicator never separates the classes; all of them, fitted on
    16 surgeons, rank and classify 16 other surgeons' trials better than a typical one."""
    train = generate_dataset(80, seed=0, n_subjects=16)
    test = generate_dataset(80, seed=1, n_subjects=16)
    y = _is_expert(train).astype(float)
    yt = _is_expert(test).astype(float)
    ind = [compute_indicators(t) for t in train]
    x = _features(ind)
    mu, sd = x.mean(axis=0), x.std(axis=0)
    xs = (x - mu) / sd
    xt = (_features([compute_indicators(t) for t in test]) - mu) / sd
    single_auc = []
    for j, key in enumerate(ind[0]):
        w = _fit_logistic(xs[:, [j]], y, lam=1e-3)
        acc = float(np.mean((_score(w, xs[:, [j]]) > 0) == y))
        assert acc < 0.95, (key, acc)  # no single indicator separates even its training set
        s = _score(w, xt[:, [j]])
        single_auc.append(_auc(s[yt == 1], s[yt == 0]))
    w = _fit_logistic(xs, y, lam=1.0)
    st = _score(w, xt)
    auc = _auc(st[yt == 1], st[yt == 0])
    assert float(np.mean((st > 0) == yt)) >= 0.78
    assert auc >= 0.88
    assert auc >= float(np.median(single_auc)) + 0.04


# ---------------------------------------------------------------- units and pixels
def test_to_pupil_units_divides_by_the_pupil_diameter():
    t = generate_trial(0.4, seed=2)
    u = to_pupil_units(t)
    assert u.units == "pupil"
    np.testing.assert_allclose(u.data * t.meta["pupil_diameter_mm"], t.data)
    assert to_pupil_units(u) is u
    with pytest.raises(SurgpathInputError):
        to_pupil_units(t.replace(units="m"))
    with pytest.raises(SurgpathInputError):
        to_pupil_units(t.replace(meta={}))
    pupil = generate_dataset(4, seed=1, units="pupil", n_subjects=2)
    assert all(p.units == "pupil" and np.abs(p.data).max() < 0.5 for p in pupil)


def test_tool_path_pixels_by_hand():
    t = Trajectory(
        np.array([[1.0, 0.0], [0.0, -2.0]]),
        ("x", "y"),
        rate=1.0,
        units="mm",
        meta={"pupil_diameter_mm": 8.0},
    )
    px = tool_path_pixels(t, (100.0, 50.0), 200.0)  # 25 px per mm
    np.testing.assert_allclose(px, [[125.0, 50.0], [100.0, 0.0]])
    mid = tool_path_pixels(t, (100.0, 50.0), np.array([200.0, 400.0]), times=[0.5, 1.0])
    np.testing.assert_allclose(mid, [[112.5, 25.0], [100.0, -50.0]])


def test_bad_arguments_are_input_errors():
    for kwargs in ({"skill": 1.5, "seed": 0}, {"skill": 0.5, "seed": 0, "rate": 10.0}):
        with pytest.raises(SurgpathInputError):
            generate_trial(**kwargs)
    with pytest.raises(SurgpathInputError):
        generate_dataset(0)
    with pytest.raises(SurgpathInputError):
        generate_dataset(4, units="px")
    with pytest.raises(SurgpathInputError):
        generate_dataset(4, n_subjects=5)
    assert SynthParams().to_dict()["tremor_hz"] == [9.0, 11.0]


# ---------------------------------------------------------------- command line
def test_cli_writes_a_dataset_folder(tmp_path, capsys):
    out = tmp_path / "synth"
    rc = main(["synth", "trajectories", str(out), "--n", "6", "--seed", "3", "--json"])
    assert rc == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert summary["trials"] == 6 and summary["seed"] == 3
    trajs = read_dataset(out)
    assert len(trajs) == 6 and {t.label for t in trajs} == {"expert", "novice"}
    record = json.loads((out / "synth.json").read_text())
    assert record["seed"] == 3 and record["rate"] == 30.0 and "params" in record
    again = generate_dataset(6, seed=3)
    np.testing.assert_allclose(trajs[0].data, again[0].data, rtol=0, atol=1e-12)
    side = json.loads((out / "trials" / f"{trajs[0].trial_id}.json").read_text())
    assert side["meta"]["provenance"]["synthetic"]["seed"] == 3
    # a non-empty folder is refused without --overwrite: one line, exit 2
    assert main(["synth", "trajectories", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not empty" in err[0]
    rc = main(["synth", "trajectories", str(out), "--n", "4", "--units", "pupil", "--overwrite"])
    assert rc == 0 and all(t.units == "pupil" for t in read_dataset(out))


def test_dataset_novices_and_experts_come_from_separated_skill_ranges():
    """Surgeons: a gap between novices (<= 0.35) and experts (>= 0.65), one stratum each,
    half of each; their trials' effective skill still varies (day form)."""
    from surgpath.data.synthetic import EXPERT_MIN_SKILL, NOVICE_MAX_SKILL, surgeon_skills

    for n in (2, 7, 8, 16):
        s = surgeon_skills(n, np.random.default_rng(n))
        assert s.shape == (n,)
        assert np.all((s <= NOVICE_MAX_SKILL) | (s >= EXPERT_MIN_SKILL)) and np.all(s <= 1)
        assert np.sum(s >= EXPERT_MIN_SKILL) == n // 2
        # one surgeon per stratum: sorted, the novices sit in successive strata of [0, 0.35]
        nov = np.sort(s[s <= NOVICE_MAX_SKILL])
        k = len(nov)
        assert np.all(np.floor(nov / (NOVICE_MAX_SKILL / k)) == np.arange(k))
    trials = generate_dataset(16, seed=2, n_subjects=8)
    trial_skill = np.array([t.meta["trial_skill"] for t in trials])
    skill = np.array([t.meta["skill"] for t in trials])
    assert np.all(trial_skill != skill) and np.std(trial_skill - skill) > 0.02


def test_trial_mean_mechanism_skill_stays_on_its_class_side():
    """No label noise: a trial's mean mechanism skill is its day form, which stays at least
    ``day_form_margin`` on its surgeon's side of 0.5, while single mechanisms still cross."""
    from surgpath.data.synthetic import EXPERT_THRESHOLD, MECHANISMS, day_form

    p = SynthParams()
    crossed = 0
    for seed in range(3):
        for t in generate_dataset(40, seed=seed):
            mech = np.array([t.meta["mechanism_skill"][m] for m in MECHANISMS])
            side = 1.0 if t.label == "expert" else -1.0
            assert side * (mech.mean() - EXPERT_THRESHOLD) >= p.day_form_margin - 0.05, t.trial_id
            assert side * (t.meta["trial_skill"] - EXPERT_THRESHOLD) >= p.day_form_margin
            crossed += int(np.any(side * (mech - EXPERT_THRESHOLD) < 0))
    assert crossed >= 10  # single mechanisms still overlap between the classes
    # the reflection keeps a huge day-to-day spread on the surgeon's side, and centres on it
    rng = np.random.default_rng(0)
    wide = SynthParams(day_form_sd=0.5)
    nov = np.array([day_form(0.3, wide, rng) for _ in range(2000)])
    exp = np.array([day_form(0.7, wide, rng) for _ in range(2000)])
    assert nov.max() <= 0.5 - wide.day_form_margin and nov.min() >= 0.0
    assert exp.min() >= 0.5 + wide.day_form_margin and exp.max() <= 1.0
    assert np.std(nov) > 0.08 and np.std(exp) > 0.08
