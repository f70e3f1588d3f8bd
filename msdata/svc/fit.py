"""Least-squares fit of SVC parameters to observed motion-sickness incidences.

:func:`fit` adjusts chosen fields of a parameter set (``free``, names of
:data:`~msdata.svc.PARAMETER_FIELDS` or the short aliases of :data:`FREE_ALIASES`) within bounds so that
the model's MSI at the observation samples of a :class:`~msdata.svc.stimuli.Stimuli` matches observed
incidences (end values or time courses) in the least-squares sense, and reports the fitted set, its
residuals, a 95 % profile-likelihood interval per free parameter and the leave-one-condition-out error.

Fast path: the conflict |Δv| does not depend on b, τ_I or P. A fit of only those runs the model once per
condition, keeps the conflict at every integration stage and redoes only the Hill function and the MSI
lag P/(τ_I s + 1)² per evaluation, with the kernel's own arithmetic (same numbers to ~1e-16 relative).
Fits that free any other gain run full batched simulations at every evaluation.

>>> from msdata.svc.stimuli import vertical_sine_stimuli, predict_incidence
>>> s = vertical_sine_stimuli([0.2, 0.3, 0.5], [0.2, 0.3, 0.4], duration_s=600.0, dt_s=0.05)
>>> y = predict_incidence(s, get_msi_params("inoue2023", b_m_s2=0.8))[0]
>>> res = fit(s, y, params="inoue2023", free=["b"], loo=False)
>>> round(res.params.b_m_s2, 6), res.fast_path
(0.8, True)
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import ParameterError, describe
from msdata.svc.params import PARAMETER_FIELDS, PARAMETER_RANGES, SVCParams, get_msi_params, range_text
from msdata.svc.stimuli import (
    ParamsLike,
    Stimuli,
    check_stimuli,
    compute_conflict_stages,
    predict_incidence,
)

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["DEFAULT_BOUNDS", "FREE_ALIASES", "LAG_FIELDS", "FitResult", "fit", "resolve_free"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
Predict = Callable[[FloatArray], FloatArray]

FREE_ALIASES: Mapping[str, str] = MappingProxyType(
    {"b": "b_m_s2", "tau": "tau_s", "tau_d": "tau_d_s", "tau_a": "tau_a_s", "tau_I": "tau_I_s", "P": "P_pct"}
)
"""Short names accepted for free parameters (``"b"`` → ``"b_m_s2"``, …)."""

DEFAULT_BOUNDS: Mapping[str, tuple[float, float]] = MappingProxyType(
    {
        "K_a": (0.0, 0.99),
        "K_w": (0.0, 5.0),
        "K_wc": (0.0, 50.0),
        "K_vc": (0.05, 50.0),
        "K_ac": (0.0, 10.0),
        "tau_s": (0.1, 50.0),
        "tau_d_s": (0.5, 50.0),
        "tau_a_s": (10.0, 2000.0),
        "b_m_s2": (0.01, 10.0),
        "tau_I_s": (30.0, 7200.0),
        "P_pct": (1.0, 100.0),
    }
)
"""Bounds used for a free parameter when none are given (units of the field)."""

LAG_FIELDS: tuple[str, ...] = ("b_m_s2", "tau_I_s", "P_pct")
"""Fields that do not change the conflict |Δv|: a fit of only these takes the fast path."""

CI_METHOD = "profile likelihood, F threshold: RSS(θ) ≤ RSS_min·(1 + F(0.95; 1, k−p)/(k−p))"


@dataclass(frozen=True, eq=False)
class FitResult:
    """Output of :func:`fit` (all incidences in %, errors in percentage points).

    Attributes
    ----------
    params
        The fitted set (named ``"<base>+fit(<fields>)"``).
    initial
        The set the fit started from.
    free
        Fitted fields (names of :data:`~msdata.svc.PARAMETER_FIELDS`).
    bounds
        Field → (lower, upper) used.
    ci
        Field → 95 % confidence interval (lower, upper) by profile likelihood (:data:`CI_METHOD`);
        an end equal to a bound means the interval is open there (``ci_open``).
    ci_open
        Field → (lower end at the bound?, upper end at the bound?).
    observed_pct, predicted_pct
        Observed and fitted incidences, (k,).
    residuals_pct
        predicted − observed, (k,).
    rmse_pct
        √mean(residuals²).
    loo_rmse_pct
        Leave-one-condition-out RMSE: each condition (all its observations) predicted by a fit to the
        others; ``None`` when not computed.
    loo_residuals_pct
        Those held-out residuals, (k,), or ``None``.
    loo_values
        Fitted values of each leave-one-out fit, (m, p) in ``free`` order, or ``None``.
    fast_path
        True when only b, τ_I, P were free (conflict computed once).
    method
        Integration method.
    n_evaluations
        Parameter sets evaluated (the whole batch of conditions each), including CI and LOO.
    success, message
        The main optimisation's status (scipy.optimize.least_squares).
    """

    params: SVCParams
    initial: SVCParams
    free: tuple[str, ...]
    bounds: Mapping[str, tuple[float, float]]
    ci: Mapping[str, tuple[float, float]]
    ci_open: Mapping[str, tuple[bool, bool]]
    observed_pct: FloatArray
    predicted_pct: FloatArray
    residuals_pct: FloatArray
    rmse_pct: float
    loo_rmse_pct: float | None
    loo_residuals_pct: FloatArray | None
    loo_values: FloatArray | None
    fast_path: bool
    method: str
    n_evaluations: int
    success: bool
    message: str
    ci_method: str = CI_METHOD

    def to_frame(self) -> pd.DataFrame:
        """One row per free parameter: ``parameter``, ``unit``, ``initial``, ``value``, ``ci_low``,
        ``ci_high`` (95 %), ``ci_low_open``, ``ci_high_open``, ``lower_bound``, ``upper_bound``."""
        import pandas as pd

        rows = []
        for name in self.free:
            lo, hi = self.ci[name]
            rows.append(
                {
                    "parameter": name,
                    "unit": PARAMETER_RANGES[name][3],
                    "initial": float(getattr(self.initial, name)),
                    "value": float(getattr(self.params, name)),
                    "ci_low": lo,
                    "ci_high": hi,
                    "ci_low_open": self.ci_open[name][0],
                    "ci_high_open": self.ci_open[name][1],
                    "lower_bound": self.bounds[name][0],
                    "upper_bound": self.bounds[name][1],
                }
            )
        return pd.DataFrame(rows)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON: the fitted set, values with 95 % intervals, RMSE and leave-one-out RMSE (%)."""

        def num(v: float | None) -> float | None:
            return None if v is None or not np.isfinite(v) else float(v)

        return {
            "params": self.params.to_dict(),
            "initial": self.initial.name,
            "free": list(self.free),
            "values": {
                k: {
                    "value": float(getattr(self.params, k)),
                    "unit": PARAMETER_RANGES[k][3],
                    "ci95": [num(self.ci[k][0]), num(self.ci[k][1])],
                    "ci_open": list(self.ci_open[k]),
                    "bounds": list(self.bounds[k]),
                }
                for k in self.free
            },
            "ci_method": self.ci_method,
            "rmse_pct": self.rmse_pct,
            "loo_rmse_pct": num(self.loo_rmse_pct),
            "n_observations": int(self.observed_pct.size),
            "fast_path": self.fast_path,
            "method": self.method,
            "n_evaluations": self.n_evaluations,
            "success": self.success,
        }


# ----------------------------------------------------------------------------------------- checks


def resolve_free(free: str | Iterable[str]) -> tuple[str, ...]:
    """Free-parameter names (fields of :data:`~msdata.svc.PARAMETER_FIELDS` or :data:`FREE_ALIASES`).

    >>> resolve_free(["b", "P_pct"])
    ('b_m_s2', 'P_pct')
    """
    names = [free] if isinstance(free, str) else list(free)
    out = [FREE_ALIASES.get(n, n) for n in names]
    unknown = [n for n, o in zip(names, out, strict=True) if o not in PARAMETER_FIELDS]
    if unknown or not out or len(set(out)) != len(out):
        raise ParameterError(
            describe(
                "invalid free parameters",
                field="free",
                expected="one or more distinct names of "
                + ", ".join(PARAMETER_FIELDS)
                + " (or the aliases "
                + ", ".join(f"{a}={f}" for a, f in FREE_ALIASES.items())
                + ")",
                found=(
                    "unknown " + ", ".join(repr(u) for u in unknown)
                    if unknown
                    else ("an empty list" if not out else f"duplicates in {names!r}")
                ),
            )
        )
    return tuple(out)


def _check_bounds(
    free: tuple[str, ...], bounds: Mapping[str, tuple[float, float]] | None, start: SVCParams
) -> dict[str, tuple[float, float]]:
    given = {FREE_ALIASES.get(k, k): v for k, v in (bounds or {}).items()}
    extra = sorted(set(given) - set(free))
    if extra:
        raise ParameterError(
            describe(
                "bounds for parameters that are not free",
                field="bounds",
                expected="keys among the free parameters " + ", ".join(free),
                found=", ".join(repr(e) for e in extra),
            )
        )
    out = {}
    for name in free:
        lo, hi = _pair(name, given.get(name, DEFAULT_BOUNDS[name]))
        rlo, incl, rhi, unit, _ = PARAMETER_RANGES[name]
        valid = (lo >= rlo if incl else lo > rlo) and (rhi is None or hi <= rhi) and lo < hi
        if not valid:
            raise ParameterError(
                describe(
                    f"bounds of {name} outside its valid range",
                    field=f"bounds[{name!r}]",
                    expected=f"lower < upper, both within {range_text(name)} {unit}",
                    found=f"({lo!r}, {hi!r})",
                )
            )
        v = float(getattr(start, name))
        if not lo <= v <= hi:
            raise ParameterError(
                describe(
                    f"start value of {name} outside its bounds",
                    field="params",
                    expected=f"{name} in [{lo:g}, {hi:g}] {unit}",
                    found=f"{v!r} in set {start.name!r}",
                    fix="widen the bounds or start from a set inside them (get_params(..., name=value))",
                )
            )
        out[name] = (lo, hi)
    return out


def _pair(name: str, value: Any) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in value)
    except (TypeError, ValueError):
        raise ParameterError(
            describe(
                f"bounds of {name} are not a (lower, upper) pair",
                field=f"bounds[{name!r}]",
                expected="two finite numbers",
                found=repr(value),
            )
        ) from None
    if not (np.isfinite(lo) and np.isfinite(hi)):
        raise ParameterError(
            describe(
                f"bounds of {name} are not finite",
                field=f"bounds[{name!r}]",
                expected="two finite numbers",
                found=repr(value),
            )
        )
    return lo, hi


def _check_observed(stimuli: Stimuli, observed: ArrayLike, n_free: int) -> FloatArray:
    check_stimuli(stimuli)
    try:
        y = np.asarray(observed, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ParameterError(
            describe("observed incidences are not numeric", field="observed", found=str(exc))
        ) from None
    k = stimuli.n_observations
    if y.size != k:
        raise ParameterError(
            describe(
                "observed incidences do not match the stimuli",
                field="observed",
                expected=f"{k} values, one per observation of the stimuli ({stimuli.n_conditions} "
                "conditions)",
                found=f"{y.size} values",
            )
        )
    if not (np.all(np.isfinite(y)) and np.all((y >= 0) & (y <= 100))):
        bad = int(np.flatnonzero(~(np.isfinite(y) & (y >= 0) & (y <= 100)))[0])
        raise ParameterError(
            describe(
                "observed incidence out of range",
                field=f"observed[{bad}]",
                expected="finite percentages in [0, 100]",
                found=repr(float(y[bad])),
            )
        )
    if k <= n_free:
        raise ParameterError(
            describe(
                "too few observations for the free parameters",
                field="observed",
                expected=f"more than {n_free} observations",
                found=f"{k}",
            )
        )
    return y


# ------------------------------------------------------------------------------------------- model


class _Model:
    """Predictions at the observations for rows of free-parameter values (one batch per call)."""

    def __init__(
        self, stimuli: Stimuli, base: SVCParams, free: tuple[str, ...], method: str, n_jobs: int
    ) -> None:
        self.stimuli, self.base, self.free, self.method, self.n_jobs = stimuli, base, free, method, n_jobs
        self.fast = set(free) <= set(LAG_FIELDS)
        self.stages = (
            compute_conflict_stages(stimuli, base, method=method, n_jobs=n_jobs)  # type: ignore[arg-type]
            if self.fast
            else None
        )
        self.n_evaluations = 0

    def params_at(self, x: FloatArray, name: str | None = None) -> SVCParams:
        changes: dict[str, Any] = {f: float(v) for f, v in zip(self.free, x, strict=True)}
        return self.base.replace(**changes, name=name or self.base.name)

    def predict(self, X: FloatArray) -> FloatArray:
        X = np.atleast_2d(X)
        self.n_evaluations += X.shape[0]
        if self.stages is not None:
            lag = np.empty((X.shape[0], 3))
            for i, x in enumerate(X):
                vals = dict(zip(self.free, x, strict=True))
                lag[i] = [vals.get(f, getattr(self.base, f)) for f in LAG_FIELDS]
            return self.stages.incidence(lag, n_jobs=self.n_jobs)
        sets = [self.params_at(x, name=f"eval{i}") for i, x in enumerate(X)]
        return predict_incidence(self.stimuli, sets, method=self.method, n_jobs=self.n_jobs)  # type: ignore[arg-type]


def _solve(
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


def _profile_ci(
    predict: Predict,
    y: FloatArray,
    x_hat: FloatArray,
    rss_min: float,
    J: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    level: float = 0.95,
) -> tuple[list[tuple[float, float]], list[tuple[bool, bool]]]:
    """Profile-likelihood interval of each parameter: where the profile RSS (the other parameters
    re-fitted) reaches RSS_min·(1 + F(level; 1, k−p)/(k−p))."""
    from scipy.optimize import brentq
    from scipy.stats import f as f_dist

    k, p = y.size, x_hat.size
    dof = k - p
    thresh = rss_min * (1.0 + float(f_dist.ppf(level, 1, dof)) / dof)
    mask = np.ones(k, dtype=bool)
    try:
        se = np.sqrt(np.diag(np.linalg.pinv(J.T @ J)) * rss_min / dof)
    except np.linalg.LinAlgError:  # pragma: no cover - pinv of a finite matrix converges
        se = np.full(p, np.nan)
    cis, opens = [], []
    for j in range(p):
        others = np.delete(np.arange(p), j)
        warm = {"x": x_hat[others]}

        def g(theta: float, j: int = j, others: Any = others, warm: dict[str, Any] = warm) -> float:
            def sub(Xs: FloatArray) -> FloatArray:
                return predict(np.insert(Xs, j, theta, axis=1))

            xs, rss, _, _ = _solve(sub, y, mask, warm["x"], lo[others], hi[others], tol=1e-8)
            warm["x"] = xs
            return rss - thresh

        ends, flags = [], []
        for direction, bound in ((-1.0, lo[j]), (1.0, hi[j])):
            warm["x"] = x_hat[others]
            s = se[j] if np.isfinite(se[j]) and se[j] > 0 else 0.05 * (hi[j] - lo[j])
            inside = float(x_hat[j])
            end, is_open = float(bound), True
            for _ in range(40):
                cand = float(np.clip(inside + direction * s, lo[j], hi[j]))
                if g(cand) > 0:
                    a, b = sorted((inside, cand))
                    warm["x"] = x_hat[others]
                    end = float(brentq(g, a, b, xtol=1e-6 * max(abs(x_hat[j]), 1e-3), rtol=1e-6))
                    is_open = False
                    break
                if cand == bound:
                    break
                inside, s = cand, 2.0 * s
            ends.append(end)
            flags.append(is_open)
        cis.append((ends[0], ends[1]))
        opens.append((flags[0], flags[1]))
    return cis, opens


def _fd_steps(X: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Forward-difference steps per row of X (backward where a step would leave the upper bound)."""
    h = 1e-6 * np.maximum(np.abs(X), 1e-3 * (hi - lo))
    return np.asarray(np.where(X + h > hi, -h, h))


def _leave_one_out(
    model: _Model, y: FloatArray, x_hat: FloatArray, J: FloatArray, lo: FloatArray, hi: FloatArray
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
            X[i], _, _, _ = _solve(model.predict, y, mk, start[i], lo, hi, tol=1e-8)
            pred_i = model.predict(X[i][None])[0]
        res[~mk] = pred_i[~mk] - y[~mk]
    return res, X


# --------------------------------------------------------------------------------------------- fit


def fit(
    stimuli: Stimuli,
    observed: ArrayLike,
    params: ParamsLike = "inoue2023",
    free: str | Iterable[str] = ("b_m_s2",),
    bounds: Mapping[str, tuple[float, float]] | None = None,
    *,
    method: Literal["rk4", "euler"] = "rk4",
    n_jobs: int = -1,
    ci: bool = True,
    loo: bool = True,
) -> FitResult:
    """Fit chosen SVC parameters to observed incidences by bounded least squares.

    Minimises Σ (MSI_model(t_j) − observed_j)² over the free parameters
    (``scipy.optimize.least_squares``, trust-region reflective, forward-difference Jacobian computed as
    one batch of simulations), starting from ``params``.

    Parameters
    ----------
    stimuli
        Conditions and observation samples (:func:`~msdata.svc.stimuli.make_stimuli`,
        :func:`~msdata.svc.stimuli.vertical_sine_stimuli`,
        :func:`~msdata.svc.validation.published_stimuli`).
    observed
        Observed incidence per observation, (k,), %, in the order of the stimuli's observations.
    params
        Start set (name, :class:`~msdata.svc.SVCParams` or mapping); the fixed fields keep its values.
    free
        Fields to fit: names of :data:`~msdata.svc.PARAMETER_FIELDS` or :data:`FREE_ALIASES` (``"b"``).
        Only b, τ_I, P (:data:`LAG_FIELDS`) → fast path.
    bounds
        Field → (lower, upper) in the field's unit; missing fields take :data:`DEFAULT_BOUNDS`. Both
        ends must lie in the field's valid range (e.g. b in (0, ∞) m/s², P in (0, 100] %).
    method
        ``"rk4"`` (default) or ``"euler"``.
    n_jobs
        Threads, -1 = all cores.
    ci
        Compute the 95 % confidence intervals by **profile likelihood**: the interval of θ_j where the
        residual sum of squares, with the other free parameters re-fitted, stays below
        RSS_min·(1 + F(0.95; 1, k − p)/(k − p)) (k observations, p free parameters; the F form of the
        likelihood-ratio interval for least squares with unknown error variance).
    loo
        Compute the leave-one-condition-out RMSE (one re-fit per condition, started from the fit).

    Returns
    -------
    FitResult

    Raises
    ------
    ParameterError
        Unknown set or free parameter, bounds outside the parameter's valid range (or lower ≥ upper),
        a start value outside the bounds, observed values whose number differs from the stimuli's
        observations (or not in [0, 100] %), no more observations than free parameters.

    Notes
    -----
    The observations are treated as independent with equal variance. Time-course points of one
    condition are correlated, so for time courses the intervals are optimistic; the leave-one-condition-
    out error removes whole conditions and is the honest measure of prediction.
    """
    start = get_msi_params(params)
    names = resolve_free(free)
    y = _check_observed(stimuli, observed, len(names))
    bd = _check_bounds(names, bounds, start)
    lo = np.array([bd[n][0] for n in names])
    hi = np.array([bd[n][1] for n in names])
    model = _Model(stimuli, start, names, method, n_jobs)
    x0 = np.array([float(getattr(start, n)) for n in names])
    everything = np.ones(y.size, dtype=bool)
    x_hat, rss, J, res = _solve(model.predict, y, everything, x0, lo, hi)
    pred = model.predict(x_hat[None])[0]
    if ci:
        cis, opens = _profile_ci(model.predict, y, x_hat, rss, J, lo, hi)
    else:
        cis, opens = [(float("nan"), float("nan"))] * len(names), [(False, False)] * len(names)
    loo_res = loo_vals = None
    if loo and np.unique(stimuli.obs_condition).size > 1:
        loo_res, loo_vals = _leave_one_out(model, y, x_hat, J, lo, hi)
    fitted = model.params_at(x_hat, name=f"{start.name}+fit({','.join(names)})")
    return FitResult(
        params=fitted,
        initial=start,
        free=names,
        bounds=MappingProxyType(bd),
        ci=MappingProxyType(dict(zip(names, cis, strict=True))),
        ci_open=MappingProxyType(dict(zip(names, opens, strict=True))),
        observed_pct=y,
        predicted_pct=pred,
        residuals_pct=pred - y,
        rmse_pct=float(np.sqrt(np.mean((pred - y) ** 2))),
        loo_rmse_pct=None if loo_res is None else float(np.sqrt(np.mean(loo_res**2))),
        loo_residuals_pct=loo_res,
        loo_values=loo_vals,
        fast_path=model.fast,
        method=method,
        n_evaluations=model.n_evaluations,
        success=bool(res.success),
        message=str(res.message),
    )
