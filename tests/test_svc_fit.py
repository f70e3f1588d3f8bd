"""msdata.svc.fit: the fast path against full simulations, recovery of known parameters within the
confidence interval, the profile-likelihood threshold against SciPy's F distribution, leave-one-out
against a re-fit done here with SciPy, and bad inputs."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats
from scipy.optimize import minimize_scalar

from msdata.errors import ParameterError
from msdata.svc import FitResult, fit, get_params, simulate
from msdata.svc.stimuli import compute_conflict_stages, make_stimuli, vertical_sine_stimuli
from msdata.svc.validation import published_stimuli

G = 9.81
FREQS = [0.15, 0.2, 0.3, 0.4, 0.5, 0.25]
ACCS = [0.1, 0.25, 0.35, 0.45, 0.5, 0.15]
TIMES_S = [300.0, 600.0, 1200.0, 1800.0, 2700.0, 3600.0]
DT = 0.2


def _direct(params, freqs, accs, times_s, T: float, dt: float, method: str = "rk4") -> np.ndarray:  # type: ignore[no-untyped-def]
    """Incidence at the observation times, each condition run on its own with simulate."""
    t = np.arange(round(T / dt) + 1) * dt
    out = []
    for fr, a in zip(freqs, accs, strict=True):
        f = np.zeros((t.size, 3))
        f[:, 2] = G + np.sqrt(2) * a * G * np.sin(2 * np.pi * fr * t)
        msi = simulate(t, np.zeros_like(f), f, params=params, method=method).msi  # type: ignore[arg-type]
        out.append(msi[np.rint(np.asarray(times_s) / dt).astype(int)])
    return np.concatenate(out)


@pytest.fixture(scope="module")
def courses():  # type: ignore[no-untyped-def]
    """Six time courses of 1 h at 5 Hz (short stimuli: the point is the fit, not the 2-h number)."""
    return vertical_sine_stimuli(FREQS, ACCS, [TIMES_S] * len(FREQS), duration_s=3600.0, dt_s=DT)


@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_fast_path_equals_full_simulation(method: str) -> None:
    s = vertical_sine_stimuli([0.2, 0.5, 0.083], [0.234, 0.444, 0.0278], [[60.0, 900.0, 1800.0]] * 3,
                              duration_s=1800.0, dt_s=0.02)  # fmt: skip
    stages = compute_conflict_stages(s, "inoue2023", method=method)  # type: ignore[arg-type]
    for b, tau, P in [(0.5, 720.0, 85.0), (0.8, 300.0, 60.0), (0.2, 1500.0, 100.0)]:
        fast = stages.incidence([b, tau, P])[0]
        p = get_params("inoue2023", b_m_s2=b, tau_I_s=tau, P_pct=P)
        full = _direct(
            p, [0.2, 0.5, 0.083], [0.234, 0.444, 0.0278], [60.0, 900.0, 1800.0], 1800.0, 0.02, method
        )
        np.testing.assert_allclose(fast, full, rtol=1e-10, atol=0)


def test_recovers_known_lag_parameters_within_ci(courses) -> None:  # type: ignore[no-untyped-def]
    truth = get_params("inoue2023", b_m_s2=0.7, tau_I_s=900.0)
    clean = _direct(truth, FREQS, ACCS, TIMES_S, 3600.0, DT)
    rng = np.random.default_rng(15)
    noisy = np.clip(clean + rng.normal(0.0, 1.5, clean.size), 0.0, 100.0)
    res = fit(courses, noisy, params="inoue2023", free=["b", "tau_I"], loo=False)
    assert isinstance(res, FitResult) and res.fast_path and res.success
    for name, value in (("b_m_s2", 0.7), ("tau_I_s", 900.0)):
        lo, hi = res.ci[name]
        assert lo < value < hi, (name, lo, value, hi)
        assert lo < getattr(res.params, name) < hi
        assert (hi - lo) < 0.3 * value  # an informative interval, not the bounds
        assert res.ci_open[name] == (False, False)
    assert 0.7 * 1.5 < res.rmse_pct < 1.3 * 1.5  # residuals at the noise level
    np.testing.assert_allclose(res.residuals_pct, res.predicted_pct - noisy)
    # the fitted set reproduces its own predictions when simulated directly
    np.testing.assert_allclose(
        res.predicted_pct, _direct(res.params, FREQS, ACCS, TIMES_S, 3600.0, DT), rtol=1e-9
    )


def test_full_path_recovers_a_gain_within_ci(courses) -> None:  # type: ignore[no-untyped-def]
    truth = get_params("inoue2023", K_a=0.3)
    clean = _direct(truth, FREQS, ACCS, TIMES_S, 3600.0, DT)
    exact = fit(courses, clean, params="inoue2023", free=["K_a"], ci=False, loo=False)
    assert not exact.fast_path
    assert exact.params.K_a == pytest.approx(0.3, rel=1e-6)
    noisy = np.clip(clean + np.random.default_rng(0).normal(0.0, 1.0, clean.size), 0.0, 100.0)
    res = fit(courses, noisy, params="inoue2023", free=["K_a"], loo=False)
    lo, hi = res.ci["K_a"]
    assert lo < 0.3 < hi and hi - lo < 0.1
    assert res.to_frame().parameter.tolist() == ["K_a"]


def test_interval_coverage_over_noise_draws(courses) -> None:  # type: ignore[no-untyped-def]
    # a 95 % interval must cover the truth in most of 12 independent draws (expected 11.4; P(< 9) = 0.2 %)
    truth = get_params("inoue2023", b_m_s2=0.6)
    clean = _direct(truth, FREQS, ACCS, TIMES_S, 3600.0, DT)
    covered = 0
    for seed in range(12):
        y = np.clip(clean + np.random.default_rng(100 + seed).normal(0.0, 2.0, clean.size), 0.0, 100.0)
        lo, hi = fit(courses, y, params="inoue2023", free=["b"], loo=False).ci["b_m_s2"]
        covered += lo < 0.6 < hi
        assert hi - lo < 0.2  # informative, not the bounds (0.01, 10)
    assert covered >= 9


def test_noise_free_data_give_the_truth(courses) -> None:  # type: ignore[no-untyped-def]
    truth = get_params("inoue2023", b_m_s2=0.35, P_pct=70.0)
    y = _direct(truth, FREQS, ACCS, TIMES_S, 3600.0, DT)
    res = fit(courses, y, params="inoue2023", free=["b_m_s2", "P_pct"], ci=False, loo=False)
    assert res.params.b_m_s2 == pytest.approx(0.35, rel=1e-6)
    assert res.params.P_pct == pytest.approx(70.0, rel=1e-6)
    assert res.rmse_pct < 1e-6
    assert res.params.name == "inoue2023+fit(b_m_s2,P_pct)"
    assert res.params.K_a == truth.K_a and res.params.tau_I_s == truth.tau_I_s


def test_profile_interval_ends_sit_on_the_f_threshold(courses) -> None:  # type: ignore[no-untyped-def]
    y = np.clip(
        _direct("inoue2023", FREQS, ACCS, TIMES_S, 3600.0, DT) + np.random.default_rng(3).normal(0, 2, 36),
        0,
        100,
    )
    res = fit(courses, y, params="wada2018", free=["b"], loo=False)
    k = y.size
    rss_min = float(np.sum(res.residuals_pct**2))
    thresh = rss_min * (1 + stats.f.ppf(0.95, 1, k - 1) / (k - 1))
    for end in res.ci["b_m_s2"]:
        pred = _direct(get_params("wada2018", b_m_s2=end), FREQS, ACCS, TIMES_S, 3600.0, DT)
        assert np.sum((pred - y) ** 2) == pytest.approx(thresh, rel=1e-4)
    # and the fit is the minimum: nearby values of b are worse (direct runs)
    for db in (-0.002, 0.002):
        pred = _direct(
            get_params("wada2018", b_m_s2=res.params.b_m_s2 + db), FREQS, ACCS, TIMES_S, 3600.0, DT
        )
        assert np.sum((pred - y) ** 2) > rss_min


def test_leave_one_condition_out_matches_a_refit_here() -> None:
    freqs, accs = [0.2, 0.3, 0.5, 0.15], [0.2, 0.3, 0.4, 0.1]
    s = vertical_sine_stimuli(freqs, accs, duration_s=1800.0, dt_s=0.1)
    y = np.array([45.0, 35.0, 20.0, 12.0])
    res = fit(s, y, params="inoue2023", free=["b"], ci=False)
    assert res.loo_residuals_pct is not None and res.loo_values is not None
    for c in range(4):
        keep = [i for i in range(4) if i != c]

        def rss(b: float, keep: list[int] = keep) -> float:
            p = get_params("inoue2023", b_m_s2=b)
            pred = _direct(p, [freqs[i] for i in keep], [accs[i] for i in keep], [1800.0], 1800.0, 0.1)
            return float(np.sum((pred - y[keep]) ** 2))

        b_c = minimize_scalar(rss, bounds=(0.05, 3.0), method="bounded", options={"xatol": 1e-7}).x
        assert res.loo_values[c, 0] == pytest.approx(b_c, rel=1e-4)
        held = _direct(get_params("inoue2023", b_m_s2=b_c), [freqs[c]], [accs[c]], [1800.0], 1800.0, 0.1)[0]
        assert res.loo_residuals_pct[c] == pytest.approx(held - y[c], abs=1e-3)
    assert res.loo_rmse_pct == pytest.approx(np.sqrt(np.mean(res.loo_residuals_pct**2)))
    assert res.loo_rmse_pct > res.rmse_pct  # held-out error exceeds the in-sample error


def test_fit_on_the_2h_grid_improves_on_the_start() -> None:
    s, obs = published_stimuli("mccauley1976_2h", dt_s=0.1)
    res = fit(s, obs.observed_pct, params="inoue2023", free=["b"], ci=False, loo=False)
    start = np.sqrt(
        np.mean(
            (_direct("inoue2023", obs.freq_hz, obs.a_rms_g, [7200.0], 7200.0, 0.1) - obs.observed_pct) ** 2
        )
    )
    assert res.rmse_pct < start
    assert 0.5 < res.params.b_m_s2 < 0.6  # the 2-h grid wants a slightly larger b than 0.5 m/s²


def test_stimuli_from_arrays_with_time_courses() -> None:
    t = np.arange(0, 601) * 0.5
    f = np.tile([0.0, 0.0, G], (2, t.size, 1))
    f[0, :, 0] = 2.0 * np.sin(2 * np.pi * 0.2 * t)  # fore-aft and lateral: the same MSI (isotropy)
    f[1, :, 1] = 2.0 * np.sin(2 * np.pi * 0.2 * t)
    s = make_stimuli(t, f, obs_times_s=[[100.0, 300.0], [300.0]], labels=["x", "y"])
    assert s.obs_condition.tolist() == [0, 0, 1] and s.obs_index.tolist() == [200, 600, 600]
    y = _direct_lateral(t, f, [200, 600, 600], [0, 0, 1])
    res = fit(s, y, params="wada2018", free=["P"], ci=False, loo=False)
    assert res.params.P_pct == pytest.approx(85.0, rel=1e-6)


def _direct_lateral(t: np.ndarray, f: np.ndarray, idx: list[int], cond: list[int]) -> np.ndarray:
    msi = [simulate(t, np.zeros_like(fi), fi, params="wada2018").msi for fi in f]
    return np.array([msi[c][i] for c, i in zip(cond, idx, strict=True)])


# ------------------------------------------------------------------------------------ bad inputs


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"params": "nope"}, r"unknown SVC parameter set.*expected one of 'wada2018'"),
        ({"free": ["zeta"]}, r"invalid free parameters \(field 'free'\).*found unknown 'zeta'"),
        ({"free": []}, r"invalid free parameters.*an empty list"),
        ({"free": ["b", "b_m_s2"]}, r"invalid free parameters.*duplicates"),
        ({"bounds": {"b": (0.0, 2.0)}}, r"b_m_s2 outside its valid range.*\(0, ∞\) m/s².*\(0.0, 2.0\)"),
        ({"free": ["P"], "bounds": {"P": (10.0, 120.0)}}, r"bounds of P_pct outside.*\(0, 100\] %"),
        ({"bounds": {"b": (2.0, 1.0)}}, r"lower < upper"),
        ({"bounds": {"K_a": (0.0, 0.5)}}, r"bounds for parameters that are not free.*'K_a'"),
        ({"bounds": {"b": (0.6, 2.0)}}, r"start value of b_m_s2 outside its bounds.*found 0.5"),
        ({"bounds": {"b": "wide"}}, r"not a \(lower, upper\) pair"),
        ({"observed": [10.0, 20.0]}, r"observed incidences do not match.*expected 3 values.*found 2"),
        ({"observed": [10.0, 20.0, 130.0]}, r"observed incidence out of range \(field 'observed\[2\]'\)"),
        ({"stimuli": "grid"}, r"stimuli of an unsupported type"),
        ({"method": "rk45"}, r"unknown SVC integration method"),
    ],
    ids=[
        "unknown-set", "unknown-free", "no-free", "duplicate-free", "b-bound-at-zero", "P-above-100",
        "lower-above-upper", "bounds-not-free", "start-outside", "bounds-not-pair", "length-mismatch",
        "observed-range", "stimuli-type", "method",
    ],
)  # fmt: skip
def test_bad_inputs_raise_parameter_error(kwargs: dict, match: str) -> None:
    s = vertical_sine_stimuli([0.2, 0.3, 0.5], [0.2, 0.3, 0.4], duration_s=60.0, dt_s=0.5)
    args = {"stimuli": s, "observed": [10.0, 20.0, 30.0], "params": "inoue2023", "free": ["b"]} | kwargs
    with pytest.raises(ParameterError, match=match):
        fit(**args, ci=False, loo=False)


def test_too_few_observations() -> None:
    s = vertical_sine_stimuli([0.2, 0.3], [0.2, 0.3], duration_s=60.0, dt_s=0.5)
    with pytest.raises(ParameterError, match=r"too few observations.*more than 2"):
        fit(s, [10.0, 20.0], free=["b", "P"])
