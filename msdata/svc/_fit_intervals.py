"""The numerics of :func:`msdata.svc.fit`: bounded least squares with a batched forward-difference
Jacobian (:func:`solve`), the profile-likelihood interval of each free parameter (:func:`profile_ci`,
each end by :func:`interval_end` from a :class:`Profile`, independently of the others) and the
leave-one-condition-out re-fits (:func:`leave_one_out`, :func:`held_out_residuals`).
Private: use :func:`msdata.svc.fit`.

The model is anything with ``predict`` (rows of free-parameter values → predictions at the
observations, one batch per call) and ``stimuli.obs_condition`` (:class:`FitModel`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "EXPOSURE_TOLERANCES",
    "MSI_TOLERANCES",
    "FitModel",
    "Profile",
    "Tolerances",
    "held_out_residuals",
    "interval_end",
    "intervals_of",
    "leave_one_out",
    "profile_ci",
    "profile_end",
    "profile_intervals",
    "solve",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
Predict = Callable[[FloatArray], FloatArray]


class _Observations(Protocol):
    @property
    def obs_condition(self) -> NDArray[np.int64]: ...


class FitModel(Protocol):
    """What the re-fits need of a model: its stimuli's condition per observation and batched predictions."""

    @property
    def stimuli(self) -> _Observations: ...

    def predict(self, X: FloatArray) -> FloatArray: ...


@dataclass(frozen=True)
class Tolerances:
    """least_squares' xtol = ftol = gtol of the fit (``fit``) and of the re-fits for intervals and
    leave-one-out (``refit``), and the relative precision of an interval end (``ci``)."""

    fit: float = 1e-10
    refit: float = 1e-8
    ci: float = 1e-6


MSI_TOLERANCES = Tolerances()
EXPOSURE_TOLERANCES = Tolerances(fit=1e-9, refit=1e-6, ci=1e-3)
"""Exposures (a person's ratings): MISC ratings are integers with ≈ 0.5 points of noise; interval ends to
1e-3 (of the value, and of the profile's distance to the threshold) and re-fits to 1e-6 are far below what
such data can tell, and cost half the evaluations."""


def solve(
    predict: Predict,
    y: FloatArray,
    mask: BoolArray,
    x0: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    tol: float = 1e-10,
) -> tuple[FloatArray, float, FloatArray, Any]:
    """Bounded least squares with a batched forward-difference Jacobian; (x, RSS, J (k_mask, p), res).
    ``tol`` is least_squares' xtol, ftol and gtol (re-fits for intervals and leave-one-out use 1e-8)."""
    from scipy.optimize import least_squares

    cache: dict[str, FloatArray] = {}

    def fun(x: FloatArray) -> FloatArray:
        pred = predict(x[None])[0]
        cache["x"], cache["pred"] = x.copy(), pred
        return np.asarray(pred[mask] - y[mask])

    def jac(x: FloatArray) -> FloatArray:
        base = cache["pred"] if "x" in cache and np.array_equal(cache["x"], x) else predict(x[None])[0]
        h = _fd_steps(x, lo, hi)
        preds = predict(x[None, :] + np.diag(h))
        return np.asarray(((preds - base[None, :]) / h[:, None])[:, mask].T)

    if x0.size == 0:  # nothing left free (a profile of a one-parameter fit)
        r = fun(x0)
        return x0, float(r @ r), np.empty((int(mask.sum()), 0)), None
    res = least_squares(
        fun, x0, jac=jac, bounds=(lo, hi), method="trf", x_scale="jac", xtol=tol, ftol=tol, gtol=tol
    )
    r = np.asarray(res.fun)
    return np.asarray(res.x), float(r @ r), np.asarray(res.jac), res


@dataclass(frozen=True, eq=False)
class Profile:
    """What every end of one fit's profile-likelihood intervals needs (:func:`interval_end`): each end
    is independent of the others, so they may be computed in any order, or in separate processes (the
    model behind ``predict`` then travels with it), with results identical to :func:`profile_ci`'s.

    What every end shares is computed once, here (plain fields, pickled with the profile): ``f_crit``,
    F(level; 1, k − p); ``thresh``, the profile RSS at an end; ``se``, the standard errors from ``J``."""

    predict: Predict
    y: FloatArray
    x_hat: FloatArray
    rss_min: float
    J: FloatArray
    lo: FloatArray
    hi: FloatArray
    level: float = 0.95
    tols: Tolerances = MSI_TOLERANCES
    f_crit: float = field(init=False)
    thresh: float = field(init=False)
    se: FloatArray = field(init=False)

    def __post_init__(self) -> None:
        from scipy.stats import f as f_dist

        dof = self.y.size - self.x_hat.size
        f_crit = float(f_dist.ppf(self.level, 1, dof))
        try:
            se = np.sqrt(np.diag(np.linalg.pinv(self.J.T @ self.J)) * self.rss_min / dof)
        except np.linalg.LinAlgError:  # pragma: no cover - pinv of a finite matrix converges
            se = np.full(self.x_hat.size, np.nan)
        object.__setattr__(self, "f_crit", f_crit)
        object.__setattr__(self, "thresh", self.rss_min * (1.0 + f_crit / dof))
        object.__setattr__(self, "se", se)

    @property
    def ends(self) -> list[tuple[int, float]]:
        """Every end, ``(parameter index, direction)``, in the order of :func:`profile_ci`."""
        return [(j, d) for j in range(self.x_hat.size) for d in (-1.0, 1.0)]


def profile_ci(
    predict: Predict,
    y: FloatArray,
    x_hat: FloatArray,
    rss_min: float,
    J: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    level: float = 0.95,
    tols: Tolerances = MSI_TOLERANCES,
) -> tuple[list[tuple[float, float]], list[tuple[bool, bool]]]:
    """Profile-likelihood interval of each parameter: where the profile RSS (the other parameters
    re-fitted) reaches RSS_min·(1 + F(level; 1, k−p)/(k−p)) (each end by :func:`interval_end`)."""
    return profile_intervals(Profile(predict, y, x_hat, rss_min, J, lo, hi, level, tols))


def profile_intervals(prof: Profile) -> tuple[list[tuple[float, float]], list[tuple[bool, bool]]]:
    """Every interval of ``prof``'s fit and its open flags, each end by :func:`interval_end` in turn."""
    return intervals_of([interval_end(prof, j, d) for j, d in prof.ends])


def intervals_of(ends: list[tuple[float, bool]]) -> tuple[list[tuple[float, float]], list[tuple[bool, bool]]]:
    """The intervals and their open flags from every end (in the order of :attr:`Profile.ends`)."""
    lows, highs = ends[0::2], ends[1::2]
    cis = [(lo_e[0], hi_e[0]) for lo_e, hi_e in zip(lows, highs, strict=True)]
    opens = [(lo_e[1], hi_e[1]) for lo_e, hi_e in zip(lows, highs, strict=True)]
    return cis, opens


def interval_end(prof: Profile, j: int, direction: float) -> tuple[float, bool]:
    """One end of parameter ``j``'s interval (``direction`` −1: the low end, +1: the high end) by
    :func:`profile_end`, the other parameters re-fitted from the fit at every θ tried; (θ, open?)."""
    y, x_hat, rss_min, lo, hi, tols = prof.y, prof.x_hat, prof.rss_min, prof.lo, prof.hi, prof.tols
    thresh, se = prof.thresh, prof.se
    mask = np.ones(y.size, dtype=bool)
    others = np.delete(np.arange(x_hat.size), j)
    warm = {"x": x_hat[others]}

    def g(theta: float) -> float:
        def sub(Xs: FloatArray) -> FloatArray:
            return prof.predict(np.insert(Xs, j, theta, axis=1))

        xs, rss, _, _ = solve(sub, y, mask, warm["x"], lo[others], hi[others], tol=tols.refit)
        warm["x"] = xs
        return rss - thresh

    bound = lo[j] if direction < 0 else hi[j]
    s = se[j] if np.isfinite(se[j]) and se[j] > 0 else 0.05 * (hi[j] - lo[j])
    return profile_end(
        g, float(x_hat[j]), s * np.sqrt(prof.f_crit), direction, float(bound), rss_min - thresh,
        tols.ci * max(abs(float(x_hat[j])), 1e-3), tols.ci,
    )  # fmt: skip


def profile_end(
    g: Callable[[float], float],
    theta_hat: float,
    width: float,
    direction: float,
    bound: float,
    g_hat: float,
    xtol: float,
    ztol: float = 0.0,
) -> tuple[float, bool]:
    """One end of a profile interval: the θ beyond ``theta_hat`` (in ``direction``, not past ``bound``)
    where ``g(θ)`` = profile RSS − threshold crosses 0 (``g(theta_hat) = g_hat < 0``); (θ, open?), open
    when ``g`` stays below 0 up to the bound (θ = the bound).

    Near the optimum the profile RSS is close to a parabola, so z(θ) = √(RSS(θ) − RSS_min) is close to a
    line through ``theta_hat``: the search starts at the Wald end ``theta_hat ± width``, extrapolates on
    that line until it brackets the crossing, then closes in by the Illinois variant of regula falsi in z
    (usually two or three profile re-fits per end), stopping when θ moves by less than ``xtol`` or z is
    within ``ztol``·√(threshold − RSS_min) of the crossing."""
    z_target = np.sqrt(-g_hat)

    def z(theta: float) -> float:
        return float(np.sqrt(max(g(theta) - g_hat, 0.0))) - z_target

    lo_t, lo_z = theta_hat, -z_target
    cand = float(np.clip(theta_hat + direction * width, min(bound, theta_hat), max(bound, theta_hat)))
    for _ in range(60):
        zc = z(cand)
        if zc >= 0.0:
            break
        if cand == bound:
            return bound, True
        # extrapolate the line through (theta_hat, −z_target) and (cand, zc) to 0, 20 % beyond
        slope = (zc + z_target) / (cand - theta_hat)
        reach = theta_hat + 1.2 * z_target / slope if slope * direction > 0 else np.inf * direction
        step = max(abs(reach - cand), abs(cand - theta_hat))
        lo_t, lo_z = cand, zc
        cand = float(np.clip(cand + direction * step, min(bound, theta_hat), max(bound, theta_hat)))
    else:  # pragma: no cover - the bound is reached within 60 doublings
        return bound, True
    a, za, b, zb = lo_t, lo_z, cand, zc
    side = 0
    for _ in range(100):
        if zb == 0.0 or abs(b - a) <= xtol:
            break
        c = b - zb * (b - a) / (zb - za)
        zc = z(c)
        if abs(zc) <= ztol * z_target:
            return c, False
        if (zc > 0) == (zb > 0):  # c replaces b, a stays: halve a's value if it stayed twice (Illinois)
            b, zb = c, zc
            if side == -1:
                za *= 0.5
            side = -1
        else:
            a, za = c, zc
            if side == 1:
                zb *= 0.5
            side = 1
    return (b if abs(zb) <= abs(za) else a), False


def _fd_steps(X: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Forward-difference steps per row of X (backward where a step would leave the upper bound)."""
    h = 1e-6 * np.maximum(np.abs(X), 1e-3 * (hi - lo))
    return np.asarray(np.where(X + h > hi, -h, h))


def leave_one_out(
    model: FitModel,
    y: FloatArray,
    x_hat: FloatArray,
    J: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    tols: Tolerances = MSI_TOLERANCES,
) -> tuple[FloatArray, FloatArray]:
    """Held-out residual of each observation from a fit without its condition; values per condition.

    All m re-fits run in lockstep: projected Gauss–Newton from one Gauss–Newton step away from the full
    fit (J, residuals at x̂), each iteration one batch of the m current points and their
    forward-difference neighbours. A re-fit that has not converged after 8 iterations, or whose RSS is
    above that of its start, is redone with scipy.optimize.least_squares.
    """
    cond = model.stimuli.obs_condition
    conds = np.unique(cond)
    masks = [cond != c for c in conds]
    r_hat = model.predict(x_hat[None])[0] - y
    X = np.array([np.clip(x_hat + np.linalg.lstsq(J[mk], -r_hat[mk], rcond=None)[0], lo, hi) for mk in masks])
    start = X.copy()
    m, p = X.shape
    done = np.zeros(m, dtype=bool)
    for _ in range(8):
        H = _fd_steps(X, lo, hi)
        batch = np.concatenate([X, *(X + H[:, j : j + 1] * np.eye(p)[j] for j in range(p))])
        pred = model.predict(batch)
        base = pred[:m]
        for i, mk in enumerate(masks):
            Jc = np.stack([(pred[(j + 1) * m + i] - base[i]) / H[i, j] for j in range(p)], axis=1)[mk]
            x_new = np.clip(X[i] + np.linalg.lstsq(Jc, y[mk] - base[i][mk], rcond=None)[0], lo, hi)
            done[i] = bool(np.all(np.abs(x_new - X[i]) <= 1e-7 * np.maximum(np.abs(X[i]), 1e-3 * (hi - lo))))
            X[i] = x_new
        if done.all():
            break
    final = model.predict(np.concatenate([X, start]))
    res = np.empty(y.size)
    for i, mk in enumerate(masks):
        rss, rss0 = (float(np.sum((final[q][mk] - y[mk]) ** 2)) for q in (i, m + i))
        pred_i = final[i]
        if not done[i] or rss > rss0:
            X[i], _, _, _ = solve(model.predict, y, mk, start[i], lo, hi, tol=tols.refit)
            pred_i = model.predict(X[i][None])[0]
        res[~mk] = pred_i[~mk] - y[~mk]
    return res, X


def held_out_residuals(model: FitModel, y: FloatArray, loo_values: FloatArray) -> FloatArray:
    """predicted − observed of each condition's observations by the fit without that condition (the
    rows of ``loo_values``, in the order of the conditions)."""
    cond = model.stimuli.obs_condition
    preds = model.predict(loo_values)
    res = np.empty(y.size)
    for i, c in enumerate(np.unique(cond)):
        out = cond == c
        res[out] = preds[i][out] - y[out]
    return res
