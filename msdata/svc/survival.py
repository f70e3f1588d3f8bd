"""Time to an event with right censoring: the Kaplan–Meier estimate and its comparison with the SVC
model's MSI(t).

Definitions (also in ``docs/validation.md``, "Your own data"):

**Kaplan–Meier.** At the distinct event times t_1 < … < t_J with d_j events among the n_j subjects still
at risk (time ≥ t_j; a subject censored at t_j is at risk at t_j), Ŝ(t) = Π_{t_j ≤ t} (1 − d_j/n_j), a
right-continuous step function; the cumulative incidence is F̂(t) = 1 − Ŝ(t).

**Greenwood variance** Var Ŝ(t) = Ŝ(t)² · Σ_{t_j ≤ t} d_j / (n_j (n_j − d_j)).

**95 % band, log–log** (Kalbfleisch & Prentice): with v(t) = Σ_{t_j ≤ t} d_j / (n_j (n_j − d_j)) and
se = √v / |ln Ŝ|, the band of S is [Ŝ^exp(+z·se), Ŝ^exp(−z·se)], z = Φ⁻¹(0.975); it stays inside (0, 1).
The band of F is 1 minus it. Pointwise, not simultaneous. Undefined (NaN) where Ŝ = 1 (before the
first event) or Ŝ = 0 (everyone had the event). This is what ``scipy.stats.ecdf(...).sf
.confidence_interval(method="log-log")`` computes (checked in the tests).

**Model as a distribution.** The model's MSI(t)/100 is read as the cumulative distribution F_m(t) of
the event time (defective: it levels off at P/100 < 1, the rest never have the event).

**Censored log-likelihood** (interval form): event times are taken as known to the recording resolution
Δ (default 1 min), an event at t_i being an event in (t_i − Δ, t_i]; a subject censored at c_i is
event-free at c_i:

    ℓ = Σ_events ln(F_m(t_i) − F_m(t_i − Δ)) + Σ_censored ln(1 − F_m(c_i)),

natural log, probabilities floored at :data:`PROB_FLOOR` (a model that gives an observed event zero
probability would otherwise score −∞; the floor is stated, not hidden: ``n_floored`` counts them). The
same ℓ of the Kaplan–Meier estimate itself (F̂ in place of F_m) is the nonparametric benchmark ``ℓ_KM``.

**KM-vs-model distance**, percentage points: ``rmse_km_pct`` = √mean_j (100·F̂(t_j) − MSI(t_j))² over the
distinct event times; ``max_abs_km_pct`` = max_j max(|100·F̂(t_j) − MSI(t_j)|, |100·F̂(t_j⁻) − MSI(t_j)|)
and at the end of follow-up, the supremum of |100·F̂ − MSI| over the follow-up when MSI(t) is
non-decreasing (a step function against a rising curve differs most at the steps' ends);
``n_in_band`` = how many MSI(t_j) lie inside the 95 % band of 100·F̂(t_j).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import ParameterError, describe

__all__ = [
    "BAND_METHOD",
    "PROB_FLOOR",
    "KaplanMeier",
    "censored_log_likelihood",
    "kaplan_meier",
    "km_distance",
    "wilson_interval",
]

FloatArray = NDArray[np.float64]

BAND_METHOD = "95 % pointwise, log-log transform (Kalbfleisch-Prentice), Greenwood variance"
"""How the Kaplan–Meier band is computed (:meth:`KaplanMeier.incidence_band_pct`), as tables state it."""

PROB_FLOOR = 1e-9
"""Lowest probability a log-likelihood term may take (so that one impossible event is finite)."""

Z_95 = 1.959963984540054
"""Φ⁻¹(0.975)."""


@dataclass(frozen=True, eq=False)
class KaplanMeier:
    """The Kaplan–Meier estimate of one sample (:func:`kaplan_meier`).

    Attributes
    ----------
    times
        Distinct event times t_j, (J,), in the unit of the input (s or min).
    n_at_risk, n_events
        n_j (time ≥ t_j) and d_j at each t_j, (J,).
    survival
        Ŝ(t_j), (J,).
    greenwood
        Σ_{t_i ≤ t_j} d_i / (n_i (n_i − d_i)), (J,) (∞ once Ŝ = 0); Var Ŝ = Ŝ² · greenwood.
    low, high
        95 % log–log band of S at t_j, (J,) (NaN where Ŝ is 0 or 1).
    censor_times
        Times of the censored subjects, sorted.
    n, follow_up
        Subjects; the largest time in the sample (event or censoring).
    """

    times: FloatArray
    n_at_risk: FloatArray
    n_events: FloatArray
    survival: FloatArray
    greenwood: FloatArray
    low: FloatArray
    high: FloatArray
    censor_times: FloatArray
    n: int
    follow_up: float

    def survival_at(self, t: ArrayLike) -> FloatArray:
        """Ŝ(t) (right-continuous: the step at t_j is included at t_j)."""
        k = np.searchsorted(self.times, np.asarray(t, dtype=np.float64), side="right")
        return np.asarray(np.concatenate([[1.0], self.survival])[k])

    def survival_before(self, t: ArrayLike) -> FloatArray:
        """Ŝ(t⁻), the value just before t."""
        k = np.searchsorted(self.times, np.asarray(t, dtype=np.float64), side="left")
        return np.asarray(np.concatenate([[1.0], self.survival])[k])

    def incidence_pct(self) -> FloatArray:
        """100·(1 − Ŝ(t_j)), the cumulative incidence at the event times, %."""
        return 100.0 * (1.0 - self.survival)

    def incidence_band_pct(self) -> tuple[FloatArray, FloatArray]:
        """The 95 % log–log band of the cumulative incidence at t_j, (low, high), %."""
        return 100.0 * (1.0 - self.high), 100.0 * (1.0 - self.low)


def _check_sample(time: ArrayLike, event: ArrayLike) -> tuple[FloatArray, NDArray[np.bool_]]:
    t = np.asarray(time, dtype=np.float64).reshape(-1)
    e = np.asarray(event).reshape(-1)
    ok_e = np.isin(e, (0, 1, True, False))
    if t.size == 0 or t.size != e.size or not np.all(np.isfinite(t)) or np.any(t < 0) or not ok_e.all():
        raise ParameterError(
            describe(
                "invalid time-to-event sample",
                field="time / event",
                expected="equal-length, non-empty arrays: finite times ≥ 0 and events 0 (censored) or 1",
                found=f"{t.size} times, {e.size} events",
            )
        )
    return t, e.astype(bool)


def kaplan_meier(time: ArrayLike, event: ArrayLike) -> KaplanMeier:
    """Kaplan–Meier estimate with Greenwood's variance and the 95 % log–log band (module docstring).

    Parameters
    ----------
    time
        Time to the event or to censoring of each subject, (n,), ≥ 0 (any unit; the result keeps it).
    event
        1 (or True) = the event happened at ``time``, 0 = censored at ``time``, (n,).

    Returns
    -------
    KaplanMeier

    Raises
    ------
    ParameterError
        Empty or unequal arrays, negative or non-finite times, events other than 0/1.

    >>> km = kaplan_meier([1, 2, 2, 3, 4], [1, 1, 0, 1, 0])
    >>> km.times.tolist(), km.n_at_risk.tolist(), km.survival.round(4).tolist()
    ([1.0, 2.0, 3.0], [5.0, 4.0, 2.0], [0.8, 0.6, 0.3])
    """
    t, e = _check_sample(time, event)
    times = np.unique(t[e])
    at_risk = (t[None, :] >= times[:, None]).sum(axis=1).astype(np.float64)
    d = (e[None, :] & (t[None, :] == times[:, None])).sum(axis=1).astype(np.float64)
    surv = np.cumprod(1.0 - d / at_risk)
    with np.errstate(divide="ignore", invalid="ignore"):
        green = np.cumsum(np.where(at_risk > d, d / (at_risk * (at_risk - d)), np.inf))
        log_s = np.log(surv)
        se = np.sqrt(green) / np.abs(log_s)
        low = surv ** np.exp(Z_95 * se)
        high = surv ** np.exp(-Z_95 * se)
    undefined = (surv <= 0.0) | (surv >= 1.0) | ~np.isfinite(se)
    low = np.where(undefined, np.nan, low)
    high = np.where(undefined, np.nan, high)
    return KaplanMeier(
        times=times,
        n_at_risk=at_risk,
        n_events=d,
        survival=surv,
        greenwood=green,
        low=low,
        high=high,
        censor_times=np.sort(t[~e]),
        n=int(t.size),
        follow_up=float(t.max()),
    )


def censored_log_likelihood(
    cdf_at: FloatArray, cdf_before: FloatArray, cdf_censor: FloatArray
) -> tuple[float, int]:
    """ℓ = Σ ln(F(t_i) − F(t_i − Δ)) + Σ ln(1 − F(c_i)) with probabilities floored at :data:`PROB_FLOOR`.

    Parameters
    ----------
    cdf_at, cdf_before
        F at each event time and Δ before it, (n_events,), probabilities in [0, 1].
    cdf_censor
        F at each censoring time, (n_censored,).

    Returns
    -------
    (float, int)
        ℓ (natural log) and how many terms were floored.

    >>> round(censored_log_likelihood(np.array([0.5]), np.array([0.25]), np.array([0.5]))[0], 6)
    -2.079442
    """
    p = np.concatenate([np.asarray(cdf_at) - np.asarray(cdf_before), 1.0 - np.asarray(cdf_censor)])
    floored = int(np.sum(~(p > PROB_FLOOR)))
    return float(np.sum(np.log(np.maximum(np.nan_to_num(p, nan=0.0), PROB_FLOOR)))), floored


def km_distance(km: KaplanMeier, model_pct_at: FloatArray, model_pct_end: float) -> dict[str, float]:
    """KM-vs-model distances (module docstring), percentage points.

    Parameters
    ----------
    km
        The Kaplan–Meier estimate.
    model_pct_at
        MSI(t_j) at the distinct event times ``km.times``, (J,), %.
    model_pct_end
        MSI at the end of follow-up ``km.follow_up``, %.

    Returns
    -------
    dict
        ``n_event_times``, ``rmse_km_pct``, ``mean_error_km_pct`` (mean of MSI − 100·F̂ at t_j),
        ``max_abs_km_pct``, ``n_in_band`` (MSI(t_j) inside the 95 % band; NaN band ends count as out).
    """
    m = np.asarray(model_pct_at, dtype=np.float64)
    f_at = km.incidence_pct()
    if f_at.size == 0:
        end = abs(model_pct_end)
        return {
            "n_event_times": 0,
            "rmse_km_pct": math.nan,
            "mean_error_km_pct": math.nan,
            "max_abs_km_pct": float(max(end, float(np.max(np.abs(m), initial=0.0)))),
            "n_in_band": 0,
        }
    f_before = 100.0 * (1.0 - km.survival_before(km.times))
    f_end = 100.0 * (1.0 - float(km.survival_at(km.follow_up)))
    lo, hi = km.incidence_band_pct()
    sup = max(
        float(np.max(np.abs(f_at - m))), float(np.max(np.abs(f_before - m))), abs(f_end - model_pct_end)
    )
    return {
        "n_event_times": int(f_at.size),
        "rmse_km_pct": float(np.sqrt(np.mean((m - f_at) ** 2))),
        "mean_error_km_pct": float(np.mean(m - f_at)),
        "max_abs_km_pct": sup,
        "n_in_band": int(np.sum((m >= lo) & (m <= hi))),
    }


def wilson_interval(p: ArrayLike, n: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Wilson's 95 % score interval of a binomial proportion p observed in n subjects.

    (p + z²/2n ± z·√(p(1 − p)/n + z²/4n²)) / (1 + z²/n), z = Φ⁻¹(0.975); p in [0, 1], n ≥ 1.

    >>> [round(float(x[0]), 4) for x in wilson_interval([0.5], [20])]
    [0.2993, 0.7007]
    """
    pa = np.asarray(p, dtype=np.float64)
    na = np.asarray(n, dtype=np.float64)
    z2 = Z_95**2
    centre = (pa + z2 / (2 * na)) / (1 + z2 / na)
    half = Z_95 * np.sqrt(pa * (1 - pa) / na + z2 / (4 * na**2)) / (1 + z2 / na)
    return np.asarray(centre - half), np.asarray(centre + half)
