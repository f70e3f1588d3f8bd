"""MISC fits (msdata.svc.fit on exposures): the symptom-stage fast path against full simulations,
Exposure.at, recovery of known parameters within the profile intervals, leave-one-exposure-out against
re-fits done here with SciPy, the Stimuli route, and bad inputs."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from msdata.errors import ParameterError, QuantityError
from msdata.svc import fit, get_params, simulate, simulate_exposure
from msdata.svc.exposures import (
    compute_symptom_stages,
    make_exposure_stimuli,
    predict_exposures,
)
from msdata.svc.stimuli import vertical_sine_stimuli

G = 9.81
UP = [0.0, 0.0, G]
TRUTH = {"b_m_s2": 0.8, "K": 30.0, "beta1_s": 40.0, "beta2_s": 20.0}


def _lateral(T: float, A: float, dt: float, roll_deg: float = 0.0) -> tuple[np.ndarray, ...]:
    """A lateral sinusoid of amplitude A (m/s²) at 0.2 Hz, optionally with the head rolling by
    ``roll_deg`` per m/s² (ω about x and gravity tilted accordingly)."""
    t = np.arange(round(T / dt) + 1) * dt
    a = A * np.sin(2 * np.pi * 0.2 * t)
    phi = np.radians(roll_deg) * a
    f = np.zeros((t.size, 3))
    f[:, 1] = a * np.cos(phi) + G * np.sin(phi)
    f[:, 2] = G * np.cos(phi) - a * np.sin(phi)
    w = np.zeros((t.size, 3))
    w[:, 0] = np.gradient(phi, dt)
    return t, w, f


def _stimuli(durs, amps, dt=0.05, every=20.0, after=300.0, roll_deg=0.0, rest_s=600.0):  # type: ignore[no-untyped-def]
    ts, ws, fs, obs, g0, rf = [], [], [], [], [], []
    for T, A in zip(durs, amps, strict=True):
        t, w, f = _lateral(T, A, dt, roll_deg)
        ts.append(t)
        ws.append(w)
        fs.append(f)
        obs.append(np.arange(every / 2, T + after, every))
        g0.append(UP)
        rf.append(f[-1] if roll_deg else UP)
    return make_exposure_stimuli(ts, ws, fs, g0=g0, rest_f=rf, obs_times_s=obs, rest_s=rest_s)


@pytest.fixture(scope="module")
def drives():  # type: ignore[no-untyped-def]
    """Four short 'drives' at 20 Hz with ratings every 20 s during the motion and 5 min of rest."""
    return _stimuli([30.0, 60.0, 90.0, 45.0], [3.0, 2.0, 2.5, 4.0])


# ---------------------------------------------------------------------------------- the fast path


@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_fast_path_equals_full_simulations(method: str) -> None:
    """The symptom stage redone from stored stage conflicts gives simulate_exposure's MISC with the same
    (fixed) rest steps, read at the nearest model sample, to 1e-10 (the unforced rest is jumped over:
    what it leaves out is H < 1e-10); the default adaptive rest to 1e-6."""
    s = _stimuli([40.0, 25.0], [3.0, 2.0], dt=0.02, every=17.0, after=400.0, roll_deg=4.0)
    stages = compute_symptom_stages(s, "inoue2025_misc", method=method)  # type: ignore[arg-type]
    for b, K, b1, b2 in [(1.9, 5.97, 23.9, 277.0), (0.5, 20.0, 60.0, 15.0), (3.0, 0.0, 5.0, 40.0)]:
        p = get_params("inoue2025_misc", b_m_s2=b, K=K, beta1_s=b1, beta2_s=b2)
        fast = stages.output([b, K, b1, b2])[0]
        full, adaptive = (
            np.concatenate(
                [
                    simulate_exposure(
                        s.t[e], s.omega[e], s.f[e], g0=s.g0[e], rest_f=s.rest_f[e], params=p, rest_s=600.0,
                        method=method, rest_scheme=scheme,  # type: ignore[arg-type]
                    ).at(s.obs_time_s[s.obs_condition == e])
                    for e in range(s.n_conditions)
                ]
            )
            for scheme in ("fixed", "adaptive")
        )  # fmt: skip
        np.testing.assert_allclose(fast, full, rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(fast, adaptive, rtol=1e-6, atol=1e-10)
        assert full.max() > 1e-3  # the comparison is of something


def test_predict_exposures_is_simulate_exposure_at(drives) -> None:  # type: ignore[no-untyped-def]
    p = get_params("inoue2025_misc", **TRUTH)
    got = predict_exposures(drives, p)[0]
    e = 2
    ex = simulate_exposure(
        drives.t[e],
        drives.omega[e],
        drives.f[e],
        g0=UP,
        rest_f=UP,
        params=p,
        rest_s=600.0,
        rest_scheme="fixed",
    )
    sel = drives.obs_condition == e
    np.testing.assert_array_equal(got[sel], ex.at(drives.obs_time_s[sel]))


def test_exposure_at_reads_the_nearest_sample() -> None:
    t, w, f = _lateral(20.0, 3.0, 0.1)
    e = simulate_exposure(t, w, f, g0=UP, rest_f=UP, params="inoue2025_misc", rest_s=10.0)
    axis = np.concatenate([e.t, e.t_rest])
    out = np.concatenate([e.output, e.output_rest])
    # exactly at samples, just either side of the midpoint between two samples, motion and rest
    for k in (0, 57, t.size - 1, t.size, t.size + 7, axis.size - 1):
        assert e.at([axis[k]])[0] == out[k]
    mid = 0.5 * (axis[30] + axis[31])
    assert e.at([mid - 1e-9])[0] == out[30] and e.at([mid + 1e-9])[0] == out[31]
    rest_mid = 0.5 * (axis[t.size + 3] + axis[t.size + 4])
    assert e.at([rest_mid + 1e-9])[0] == out[t.size + 4]
    with pytest.raises(ParameterError, match=r"time outside the exposure and its rest.*times_s\[0\]"):
        e.at([axis[-1] + 1.0])


# ---------------------------------------------------------------------------------- recovery


def test_recovers_four_parameters_within_profile_intervals(drives) -> None:  # type: ignore[no-untyped-def]
    truth = get_params("inoue2025_misc", **TRUTH)
    clean = predict_exposures(drives, truth)[0]
    assert clean.max() > 4.0  # ratings span several MISC points
    rng = np.random.default_rng(16)
    inside = 0
    for _ in range(6):
        y = np.clip(clean + rng.normal(0.0, 0.1, clean.size), 0.0, 10.0)
        res = fit(drives, y, params="inoue2025_misc", loo=False)
        assert res.free == ("b_m_s2", "K", "beta1_s", "beta2_s") and res.fast_path and res.success
        assert res.quantity == "misc" and res.params.name == "inoue2025_misc+fit(b_m_s2,K,beta1_s,beta2_s)"
        inside += all(res.ci[f][0] <= v <= res.ci[f][1] for f, v in TRUTH.items())
        for f, v in TRUTH.items():
            lo, hi = res.ci[f]
            assert lo < getattr(res.params, f) < hi
            assert hi - lo < 0.5 * v  # informative, not the bounds
        assert 0.7 * 0.1 < res.rmse < 1.3 * 0.1
        np.testing.assert_allclose(res.residuals, res.predicted - y)
        # the fitted set reproduces its predictions when simulated directly
        np.testing.assert_allclose(
            res.predicted, predict_exposures(drives, res.params)[0], rtol=1e-8, atol=1e-9
        )
    assert inside >= 4  # joint coverage of four 95 % intervals: ≈ 0.8 expected


def test_interval_ends_sit_on_the_f_threshold(drives) -> None:  # type: ignore[no-untyped-def]
    from scipy import stats

    clean = predict_exposures(drives, get_params("inoue2025_misc", **TRUTH))[0]
    y = np.clip(clean + np.random.default_rng(3).normal(0.0, 0.1, clean.size), 0, 10)
    res = fit(drives, y, params=get_params("inoue2025_misc", **TRUTH), free=["b", "beta2"], loo=False)
    k, p = y.size, 2
    rss = float(np.sum(res.residuals**2))
    thresh = rss * (1 + stats.f.ppf(0.95, 1, k - p) / (k - p))
    for name, other in (("b_m_s2", "beta2_s"), ("beta2_s", "b_m_s2")):
        for end in res.ci[name]:
            # the profile at the end: re-fit the other parameter by a 1-D search on full simulations
            def rss_at(v: float, name: str = name, other: str = other, end: float = end) -> float:
                q = get_params("inoue2025_misc", **{**TRUTH, name: end, other: v})
                return float(np.sum((predict_exposures(drives, q)[0] - y) ** 2))

            near = getattr(res.params, other)
            best = minimize_scalar(
                rss_at, bounds=(0.5 * near, 2 * near), method="bounded", options={"xatol": 1e-7}
            )
            assert best.fun == pytest.approx(thresh, rel=2e-3)


def test_leave_one_exposure_out_against_scipy_refits(drives) -> None:  # type: ignore[no-untyped-def]
    clean = predict_exposures(drives, get_params("inoue2025_misc", **TRUTH))[0]
    y = np.clip(clean + np.random.default_rng(5).normal(0.0, 0.1, clean.size), 0, 10)
    res = fit(drives, y, params=get_params("inoue2025_misc", **TRUTH), free=["b"], ci=False)
    assert res.loo_values is not None and res.loo_residuals is not None
    for c in range(drives.n_conditions):
        keep = drives.obs_condition != c

        def rss(b: float, keep: np.ndarray = keep) -> float:
            pred = predict_exposures(drives, get_params("inoue2025_misc", **{**TRUTH, "b_m_s2": b}))[0]
            return float(np.sum((pred[keep] - y[keep]) ** 2))

        b_c = minimize_scalar(rss, bounds=(0.3, 2.0), method="bounded", options={"xatol": 1e-9}).x
        assert res.loo_values[c, 0] == pytest.approx(b_c, rel=1e-4)
        held = predict_exposures(drives, get_params("inoue2025_misc", **{**TRUTH, "b_m_s2": b_c}))[0]
        np.testing.assert_allclose(res.loo_residuals[~keep], held[~keep] - y[~keep], atol=1e-4)
    assert res.loo_rmse is not None and res.loo_rmse >= res.rmse


def test_full_path_for_a_sensory_gain(drives) -> None:  # type: ignore[no-untyped-def]
    """A gain that shapes the conflict (K_a) takes the full path and is recovered from clean data."""
    truth = get_params("inoue2025_misc", **TRUTH, K_a=0.3)
    y = predict_exposures(drives, truth)[0]
    res = fit(drives, y, params=get_params("inoue2025_misc", **TRUTH), free=["K_a"], ci=False, loo=False)
    assert not res.fast_path
    assert res.params.K_a == pytest.approx(0.3, rel=1e-5)


def test_stimuli_route_for_a_misc_set() -> None:
    """fit() with Stimuli and a MISC set: each condition from the rest equilibrium of its first sample,
    read where the Stimuli say; the fitted set reproduces simulate().misc there."""
    s = vertical_sine_stimuli([0.2, 0.25, 0.18], [0.4, 0.5, 0.3], [[300.0, 600.0, 900.0]] * 3,
                              duration_s=900.0, dt_s=0.1)  # fmt: skip
    truth = get_params("inoue2025_misc", b_m_s2=1.2, beta2_s=150.0)

    def direct(p) -> np.ndarray:  # type: ignore[no-untyped-def]
        out = []
        for i in range(3):
            m = simulate(s.t, np.zeros_like(s.f[i]), s.f[i], params=p).misc
            out.append(m[s.obs_index[s.obs_condition == i]])
        return np.concatenate(out)

    y = direct(truth)
    res = fit(s, y, params="inoue2025_misc", free=["b", "beta2"], ci=False, loo=False)
    assert res.params.b_m_s2 == pytest.approx(1.2, rel=1e-5)
    assert res.params.beta2_s == pytest.approx(150.0, rel=1e-5)
    np.testing.assert_allclose(res.predicted, direct(res.params), rtol=1e-9, atol=1e-12)


# ---------------------------------------------------------------------------------- names and errors


def test_results_say_what_they_hold(drives) -> None:  # type: ignore[no-untyped-def]
    y = predict_exposures(drives, get_params("inoue2025_misc", **TRUTH))[0]
    res = fit(drives, y, params=get_params("inoue2025_misc", **TRUTH), free=["b"], ci=False, loo=False)
    with pytest.raises(QuantityError, match=r"MISC ratings, not of incidences.*read \.rmse"):
        _ = res.rmse_pct
    d = res.to_dict()
    assert d["quantity"] == "misc" and "rmse_misc" in d and "rmse_pct" not in d
    assert d["values"]["b_m_s2"]["unit"] == "m/s²"
    frame = res.to_frame()
    assert frame["parameter"].tolist() == ["b_m_s2"] and frame["unit"].tolist() == ["m/s²"]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"free": ["tau_I"]}, r"invalid free parameters.*beta1_s.*found unknown 'tau_I'"),
        ({"observed": "eleven"}, r"observed MISC ratings are not numeric"),
        ({"observed_value": 11.0}, r"observed MISC rating out of range \(field 'observed\[0\]'\).*\[0, 10\]"),
        ({"bounds": {"K": (-1.0, 5.0)}}, r"bounds of K outside its valid range.*\[0, ∞\)"),
        ({"bounds": {"beta1": (1.0, 10.0)}}, r"start value of beta1_s outside its bounds.*23.9"),
    ],
    ids=["msi-field", "not-numeric", "above-10", "K-negative", "start-outside"],
)
def test_bad_inputs(drives, kwargs: dict, match: str) -> None:  # type: ignore[no-untyped-def]
    y = np.ones(drives.n_observations)
    if "observed_value" in kwargs:
        y[0] = kwargs.pop("observed_value")
    args = {"observed": y, "free": ["b", "K", "beta1"]} | kwargs
    with pytest.raises(ParameterError, match=match):
        fit(drives, params="inoue2025_misc", ci=False, loo=False, **args)


def test_exposure_stimuli_checks() -> None:
    t, w, f = _lateral(10.0, 1.0, 0.1)
    with pytest.raises(ParameterError, match=r"observation times outside the exposure.*obs_times_s\[0\]"):
        make_exposure_stimuli([t], [w], [f], g0=[UP], rest_f=[UP], obs_times_s=[[5.0, 200.0]], rest_s=60.0)
    with pytest.raises(ParameterError, match=r"exposure lists of different lengths"):
        make_exposure_stimuli([t, t], [w], [f], g0=[UP], rest_f=[UP], obs_times_s=[[5.0]])
    with pytest.raises(ParameterError, match=r"g0 is not one usable gravity vector per exposure"):
        make_exposure_stimuli([t], [w], [f], g0=[[0.0, 0.0, 0.0]], rest_f=[UP], obs_times_s=[[5.0]])
    with pytest.raises(ParameterError, match=r"sample times are not uniform \(field 't\[0\]'\)"):
        tt = t.copy()
        tt[3] += 0.03
        make_exposure_stimuli([tt], [w], [f], g0=[UP], rest_f=[UP], obs_times_s=[[5.0]])
    with pytest.raises(ParameterError, match=r"needs a MISC parameter set"):
        compute_symptom_stages(
            make_exposure_stimuli([t], [w], [f], g0=[UP], rest_f=[UP], obs_times_s=[[5.0]]), "wada2018"
        )


def test_interval_ends_computed_apart_equal_the_serial_intervals(drives) -> None:  # type: ignore[no-untyped-def]
    """``ci="later"``: each end of each interval computed on its own (from a pickled copy, as in another
    process, in reverse order) gives, once put together, the very result of ``ci=True`` (the same code
    on the same numbers: identical, not close), the parameter sets evaluated included."""
    import pickle

    from msdata.svc.fit import pending_end, with_intervals

    clean = predict_exposures(drives, get_params("inoue2025_misc", **TRUTH))[0]
    y = np.clip(clean + np.random.default_rng(7).normal(0.0, 0.1, clean.size), 0, 10)
    serial = fit(drives, y, params="inoue2025_misc", free=["b", "K", "beta2"])
    later = fit(drives, y, params="inoue2025_misc", free=["b", "K", "beta2"], ci="later")
    assert later.pending is not None and serial.pending is None
    assert all(np.isnan(v).all() for v in later.ci.values())
    blob = pickle.dumps(later.pending)
    ends = {e: pending_end(pickle.loads(blob), *e) for e in reversed(later.pending.ends)}
    done = with_intervals(later, [ends[e] for e in later.pending.ends])
    assert dict(done.ci) == dict(serial.ci) and dict(done.ci_open) == dict(serial.ci_open)
    assert done.n_evaluations == serial.n_evaluations and done.pending is None
    np.testing.assert_array_equal(done.loo_residuals, serial.loo_residuals)
    assert done.params == serial.params
    with pytest.raises(ParameterError, match="the intervals do not match the fit"):
        with_intervals(later, [ends[e] for e in later.pending.ends][:-1])
    with pytest.raises(ParameterError, match="nothing pending"):
        with_intervals(serial, [])


class _Linear:
    """A linear model, y = A·x (picklable, as the fits' models are)."""

    def __init__(self, A: np.ndarray) -> None:
        self.A = A

    def __call__(self, X: np.ndarray) -> np.ndarray:
        return np.asarray(X @ self.A.T)


def test_profile_computes_what_the_ends_share_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """A :class:`Profile` holds the F quantile, the threshold and the standard errors from its
    construction (pickled with it): an end computed from a pickled copy needs neither ``f.ppf`` nor
    ``pinv`` again. On a linear model they are the textbook values, and the profile interval is the
    exact one, x̂ ± se·√F(0.95; 1, k − p)."""
    import pickle

    import scipy.stats

    from msdata.svc._fit_intervals import Profile, interval_end, solve

    rng = np.random.default_rng(3)
    A = np.column_stack([np.ones(30), np.linspace(0.0, 3.0, 30)])
    y = A @ [1.0, 0.5] + rng.normal(0.0, 0.2, 30)
    predict = _Linear(A)
    lo, hi = np.array([-10.0, -10.0]), np.array([10.0, 10.0])
    x_hat, rss, J, _ = solve(predict, y, np.ones(30, dtype=bool), np.zeros(2), lo, hi)
    prof = pickle.loads(pickle.dumps(Profile(predict, y, x_hat, rss, J, lo, hi)))
    f_crit = scipy.stats.f.ppf(0.95, 1, 28)
    se = np.sqrt(np.diag(np.linalg.inv(A.T @ A)) * rss / 28)
    assert prof.f_crit == pytest.approx(f_crit, rel=1e-12)
    assert prof.thresh == pytest.approx(rss * (1 + f_crit / 28), rel=1e-12)
    np.testing.assert_allclose(prof.se, se, rtol=1e-6)

    def gone(*_a: object, **_k: object) -> None:
        raise AssertionError("recomputed for an end")

    monkeypatch.setattr(np.linalg, "pinv", gone)
    monkeypatch.setattr(scipy.stats.f, "ppf", gone)
    for j in range(2):
        for d in (-1.0, 1.0):
            end, is_open = interval_end(prof, j, d)
            assert not is_open
            assert end == pytest.approx(x_hat[j] + d * se[j] * np.sqrt(f_crit), rel=1e-5)
