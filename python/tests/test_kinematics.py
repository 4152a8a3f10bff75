"""The kinematic statistics of a reach (``intent_assist.kinematics``)
against closed-form reaches: a minimum-jerk reach (Flash & Hogan 1985:
peak speed 1.875·A/T at mid-movement, symmetric, no correction), two
joined reaches (one correction), a bump toward a competing goal, a
tremor at rest, and the recogniser's PSD written out with numpy."""

import numpy as np
import pytest

from intent_assist import kinematics as kin
from intent_assist.people import import_mousetrap

from test_people import MOUSETRAP

RATE = 100.0


def min_jerk(tau):
    """Minimum-jerk position share s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, clipped to [0, 1]."""
    tau = np.clip(tau, 0.0, 1.0)
    return 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5


def reach(amplitude=0.1, duration=1.0, rest=0.3, after=0.2):
    t = np.arange(0.0, rest + duration + after, 1 / RATE)
    x = amplitude * min_jerk((t - rest) / duration)
    return t, np.column_stack([x, np.zeros_like(x)])


def test_a_minimum_jerk_reach_has_its_closed_form_statistics():
    a, T, rest = 0.1, 1.0, 0.3
    t, p = reach(a, T, rest)
    s = kin.reach_statistics(t, p, target=(a, 0.0))
    # The 5-sample average lowers the peak by about (h²/6)·|v''|/v = 0.1 %.
    assert s.peak_speed_mps == pytest.approx(1.875 * a / T, rel=3e-3)
    assert s.time_to_peak == pytest.approx(0.5, abs=0.01)
    assert abs(s.skew) < 0.01
    assert s.corrections == 0
    assert s.vo_vp_fast == 0.0 and s.vo_vp_whole == 0.0
    assert s.deviation == 0.0
    # Onset where 30τ²(1 − τ)² = 0.1875: τ = (1 − √(1 − 4√0.00625))/2.
    tau_on = (1 - np.sqrt(1 - 4 * np.sqrt(0.00625))) / 2
    assert s.rest_before_onset_s == pytest.approx(rest + tau_on * T, abs=1.5 / RATE)
    assert s.movement_time_s == pytest.approx((1 - 2 * tau_on) * T, abs=3 / RATE)
    assert s.rest_jitter_mps == pytest.approx(0.0, abs=1e-12)
    assert np.isnan(kin.reach_statistics(*reach(0.1, 1.0, rest=0.0), target=(0.1, 0.0)).rest_jitter_mps)
    assert s.distance_m == pytest.approx(a)
    np.testing.assert_allclose(s.endpoint_m, [a, 0.0])


def test_a_second_reach_after_the_first_is_one_correction_and_skews_the_profile():
    t = np.arange(0.0, 2.0, 1 / RATE)
    x = 0.08 * min_jerk((t - 0.1) / 0.8) + 0.02 * min_jerk((t - 1.0) / 0.5)
    s = kin.reach_statistics(t, np.column_stack([x, 0 * x]), target=(0.1, 0.0))
    assert s.corrections == 1
    assert s.skew > 0.3  # the peak comes early in the whole movement
    # Overlapping so much that the speed never dips below 70 %: no correction.
    y = 0.08 * min_jerk((t - 0.1) / 0.8) + 0.02 * min_jerk((t - 0.4) / 0.5)
    assert kin.reach_statistics(t, np.column_stack([y, 0 * y]), target=(0.1, 0.0)).corrections == 0


def test_the_deviation_is_signed_toward_the_competing_goal():
    a, h = 0.2, 0.015
    t = np.arange(0.0, 1.5, 1 / RATE)
    s_ = min_jerk((t - 0.2) / 1.0)
    p = np.column_stack([a * s_, h * np.sin(np.pi * s_)])
    toward = kin.reach_statistics(t, p, target=(a, 0.0), competitor=(0.0, 0.3))
    away = kin.reach_statistics(t, p, target=(a, 0.0), competitor=(0.0, -0.3))
    plain = kin.reach_statistics(t, p, target=(a, 0.0))
    assert toward.deviation == pytest.approx(h / a, rel=1e-3)
    assert away.deviation == pytest.approx(-h / a, rel=1e-3)
    assert plain.deviation == pytest.approx(h / a, rel=1e-3)
    assert toward.vo_vp_fast > 0


def test_rest_jitter_is_the_rms_speed_of_the_tremor_before_onset():
    t, p = reach(0.1, 1.0, rest=1.0)
    amp, f = 2e-5, 10.0
    before = t < 1.0
    p[before, 1] += amp * np.sin(2 * np.pi * f * t[before])
    s = kin.reach_statistics(t, p, target=(0.1, 0.0))
    rest = t < s.rest_before_onset_s - kin.REST_GUARD_S - 1e-9
    v = np.gradient(p, 1 / RATE, axis=0)[rest]
    assert s.rest_jitter_mps == pytest.approx(np.sqrt(np.mean(np.sum(v ** 2, axis=1))), rel=1e-12)
    # Central differences of a 10 Hz sine at 100 Hz: amplitude·sin(ωΔt)/Δt.
    assert s.rest_jitter_mps == pytest.approx(amp * np.sin(2 * np.pi * f / RATE) * RATE / np.sqrt(2), rel=0.05)


def test_the_spectrum_is_the_recogniser_psd_over_the_movement():
    t, p = reach(0.1, 1.0)
    s = kin.reach_statistics(t, p, target=(0.1, 0.0))
    v = np.gradient(p, 1 / RATE, axis=0)[:, 0]
    on = int(round(s.rest_before_onset_s * RATE))
    off = on + int(round(s.movement_time_s * RATE))
    x = v[on:off + 1]
    k, hop = 16, 8
    h = np.hamming(k)
    frames = np.array([x[i:i + k] for i in range(0, len(x) - k + 1, hop)])
    power = np.abs(np.fft.rfft(frames * h, axis=1)) ** 2 / (k * np.sum(h ** 2))
    power[:, 1:-1] *= 2
    np.testing.assert_allclose(s.spectrum_parallel, power.mean(axis=0), rtol=1e-5, atol=1e-12)
    assert np.all(s.spectrum_orthogonal == 0.0)


def test_endpoint_spread_is_the_sd_along_the_axis_over_the_width():
    t, p = reach()
    stats = []
    for d in (-0.002, 0.002):
        q = p.copy()
        q[-1] += [d, 0.001]
        stats.append(kin.reach_statistics(t, q, target=(0.1, 0.0)))
    spread = kin.endpoint_spread(stats, [(0, 0)] * 2, [(0.1, 0.0)] * 2, width_m=0.01)
    assert spread == pytest.approx(0.004 / np.sqrt(2) / 0.01)
    with pytest.raises(ValueError):
        kin.endpoint_spread(stats[:1], [(0, 0)], [(0.1, 0)], 0.01)


def test_bad_reaches_are_refused():
    t, p = reach()
    with pytest.raises(ValueError):
        kin.reach_statistics(t[:2], p[:2], (0.1, 0))
    with pytest.raises(ValueError):
        kin.reach_statistics(t ** 2, p, (0.1, 0))
    with pytest.raises(ValueError):
        kin.reach_statistics(t, np.zeros_like(p), (0.1, 0))


def test_the_operator_reaches_end_at_acquisition_and_start_at_rest():
    reaches = kin.operator_reaches((0.08, 0.06), 0.01, seeds=[0], mirrored=False)
    assert len(reaches) == 4  # one per paper subject
    for r in reaches:
        assert r.distance_m == pytest.approx(0.1)
        assert np.hypot(*(r.endpoint_m - [0.08, 0.06])) < 0.01  # inside the target
        assert 0.02 < r.peak_speed_mps < 1.0 and r.rest_before_onset_s > 0


def test_the_mousetrap_reaches_are_the_imported_trials_on_the_grid(tmp_path):
    if not (MOUSETRAP / "KH2017_trials.csv").exists():
        pytest.skip(f"the real people's data are not at {MOUSETRAP}")
    import_mousetrap(MOUSETRAP, tmp_path, subjects=[1])
    reaches = kin.mousetrap_reaches(tmp_path, [1])
    assert len(reaches) == 19  # every person's trials
    s = kin.summarise(reaches)
    assert s["peak_speed_mps"]["n"] == 19 and 0.3 < s["peak_speed_mps"]["median"] < 5.0
    assert kin.mousetrap_reaches(tmp_path, [2]) == []


def _reaches(rng, n, second_share):
    """Minimum-jerk reaches of random duration, a share of them with a
    second, corrective reach."""
    out = []
    for i in range(n):
        t = np.arange(0.0, 2.5, 1 / RATE)
        T = rng.uniform(0.5, 1.0)
        x = 0.1 * min_jerk((t - 0.2) / T)
        if i < second_share * n:
            x = 0.085 * min_jerk((t - 0.2) / T) + 0.015 * min_jerk((t - 0.3 - T) / 0.4)
        y = rng.normal(0, 1e-4) * np.sin(np.pi * min_jerk((t - 0.2) / T))
        out.append(kin.reach_statistics(t, np.column_stack([x, y]), target=(0.1, 0.0), competitor=(0.0, 0.1)))
    return out


def test_the_two_sample_auc_tells_apart_only_what_differs():
    pytest.importorskip("sklearn")
    rng = np.random.default_rng(7)
    same = kin.two_sample_auc(_reaches(rng, 60, 0.0), _reaches(rng, 60, 0.0))
    apart = kin.two_sample_auc(_reaches(rng, 60, 0.0), _reaches(rng, 60, 1.0))
    assert 0.3 < same < 0.7, same
    assert apart > 0.95, apart
    n = len(kin.SHAPE_FIELDS)
    assert kin.reach_features(_reaches(rng, 3, 0.0)).shape == (3, n)
    f = kin.reach_features(_reaches(rng, 3, 0.0), "shape+spectrum")
    assert f.shape == (3, n + 2 * 9)
    np.testing.assert_allclose(np.nansum(f[:, n:n + 9], axis=1), 1.0)
    assert kin.reach_features(_reaches(rng, 3, 0.0), "all").shape == (3, len(kin.FIELDS) + 2 * 9)
    with pytest.raises(ValueError):
        kin.reach_features([], "speed")
