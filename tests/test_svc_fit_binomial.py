"""msdata.svc.fit with loss="binomial": the estimate against a maximum of SciPy's binomial
log-likelihood found here with direct simulations, the quasi-likelihood interval ends against the
deviance threshold computed here, the invariance to a common subject count, held-out residuals against
direct simulations, and bad inputs."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats
from scipy.optimize import minimize_scalar

from msdata.errors import ParameterError
from msdata.svc import fit, get_params, simulate
from msdata.svc.fit import CI_METHOD_BINOMIAL
from msdata.svc.stimuli import vertical_sine_stimuli

G = 9.81
FREQS = [0.15, 0.2, 0.3, 0.4, 0.5, 0.25]
ACCS = [0.1, 0.25, 0.35, 0.45, 0.5, 0.15]
TIMES_S = [600.0, 1800.0, 3600.0]
N = np.repeat([10, 40, 15, 60, 20, 30], len(TIMES_S)).astype(float)
DT = 0.2
TRUE_B = 0.6


def _direct(b: float) -> np.ndarray:
    """MSI (%) at the observation times, every condition run on its own with simulate."""
    t = np.arange(round(3600.0 / DT) + 1) * DT
    params = get_params("inoue2023", b_m_s2=b)
    out = []
    for fr, a in zip(FREQS, ACCS, strict=True):
        f = np.zeros((t.size, 3))
        f[:, 2] = G + np.sqrt(2) * a * G * np.sin(2 * np.pi * fr * t)
        msi = simulate(t, np.zeros_like(f), f, params=params).msi
        out.append(msi[np.rint(np.asarray(TIMES_S) / DT).astype(int)])
    return np.concatenate(out)


def _deviance(b: float, k: np.ndarray, n: np.ndarray) -> float:
    """2 (log L of the saturated model − log L at b), from SciPy's binomial pmf."""
    p = np.clip(_direct(b) / 100.0, 1e-9, 1 - 1e-9)
    saturated = stats.binom.logpmf(k, n, k / n)
    return float(2.0 * np.sum(saturated - stats.binom.logpmf(k, n, p)))


@pytest.fixture(scope="module")
def data():  # type: ignore[no-untyped-def]
    stim = vertical_sine_stimuli(FREQS, ACCS, [TIMES_S] * len(FREQS), duration_s=3600.0, dt_s=DT)
    rng = np.random.default_rng(7)
    k = rng.binomial(N.astype(int), _direct(TRUE_B) / 100.0).astype(float)
    return stim, k


def test_binomial_estimate_is_the_maximum_likelihood(data) -> None:  # type: ignore[no-untyped-def]
    stim, k = data
    res = fit(stim, 100.0 * k / N, free=["b"], loss="binomial", n_subjects=N, ci=False, loo=False)
    ref = minimize_scalar(lambda b: _deviance(b, k, N), bounds=(0.3, 1.2), method="bounded",
                          options={"xatol": 1e-7})  # fmt: skip
    assert res.params.b_m_s2 == pytest.approx(ref.x, rel=1e-4)
    assert res.deviance == pytest.approx(_deviance(res.params.b_m_s2, k, N), rel=1e-6)
    assert res.dispersion == pytest.approx(res.deviance / (k.size - 1))
    # unequal counts matter: least squares weighs every observation alike and lands elsewhere
    ls = fit(stim, 100.0 * k / N, free=["b"], ci=False, loo=False)
    assert abs(ls.params.b_m_s2 - res.params.b_m_s2) > 1e-4
    assert res.loss == "binomial" and res.to_dict()["loss"] == "binomial"


def test_quasi_likelihood_interval_ends_sit_on_the_deviance_threshold(data) -> None:  # type: ignore[no-untyped-def]
    stim, k = data
    res = fit(stim, 100.0 * k / N, free=["b"], loss="binomial", n_subjects=N, loo=False)
    dof = k.size - 1
    d_min = _deviance(res.params.b_m_s2, k, N)
    thresh = d_min * (1 + stats.f.ppf(0.95, 1, dof) / dof)
    lo, hi = res.ci["b_m_s2"]
    assert lo < TRUE_B < hi
    for end in (lo, hi):
        assert _deviance(end, k, N) == pytest.approx(thresh, rel=1e-4)
    assert res.ci_method == CI_METHOD_BINOMIAL


def test_a_common_count_changes_neither_the_fit_nor_the_interval(data) -> None:  # type: ignore[no-untyped-def]
    stim, k = data
    y = 100.0 * k / N
    relative = fit(stim, y, free=["b"], loss="binomial", loo=False)
    counted = fit(stim, y, free=["b"], loss="binomial", n_subjects=25, loo=False)
    assert relative.params.b_m_s2 == pytest.approx(counted.params.b_m_s2, rel=1e-6)
    np.testing.assert_allclose(relative.ci["b_m_s2"], counted.ci["b_m_s2"], rtol=1e-5)
    assert relative.dispersion is None and relative.deviance is None
    assert counted.dispersion is not None and counted.dispersion > 0


def test_held_out_residuals_are_incidence_points(data) -> None:  # type: ignore[no-untyped-def]
    stim, k = data
    y = 100.0 * k / N
    res = fit(stim, y, free=["b"], loss="binomial", n_subjects=N, ci=False)
    assert res.loo_values is not None and res.loo_residuals is not None
    per = len(TIMES_S)
    for i in (0, 3):
        rows = slice(i * per, (i + 1) * per)
        pred = _direct(float(res.loo_values[i, 0]))[rows]
        np.testing.assert_allclose(res.loo_residuals[rows], pred - y[rows], rtol=1e-8, atol=1e-8)
    assert res.loo_rmse == pytest.approx(float(np.sqrt(np.mean(res.loo_residuals**2))))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"loss": "l1"}, "unknown loss"),
        ({"loss": "binomial", "n_subjects": [10, 20]}, "bad subject counts"),
        ({"loss": "binomial", "n_subjects": -3}, "bad subject counts"),
        ({"loss": "binomial", "n_subjects": "many"}, "not numeric"),
        ({"n_subjects": 20}, "only by the binomial loss"),
    ],
)
def test_bad_loss_options(data, kwargs: dict, match: str) -> None:  # type: ignore[no-untyped-def]
    stim, k = data
    with pytest.raises(ParameterError, match=match):
        fit(stim, 100.0 * k / N, free=["b"], ci=False, loo=False, **kwargs)


def test_binomial_loss_refused_for_misc_ratings(data) -> None:  # type: ignore[no-untyped-def]
    stim, _ = data
    with pytest.raises(ParameterError, match="not MISC ratings"):
        fit(
            stim,
            np.full(stim.n_observations, 2.0),
            params="inoue2025_misc",
            loss="binomial",
            ci=False,
            loo=False,
        )
