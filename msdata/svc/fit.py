"""Least-squares fit of SVC parameters to observed motion-sickness incidences.

:func:`fit` adjusts chosen fields of a parameter set (``free``, names of
:data:`~msdata.svc.PARAMETER_FIELDS` or the short aliases of :data:`FREE_ALIASES`) within bounds so that
the model's MSI at the observation samples of a :class:`~msdata.svc.stimuli.Stimuli` matches observed
incidences (end values or time courses) in the least-squares sense, and reports the fitted set, its
residuals, a 95 % profile-likelihood interval per free parameter and the leave-one-condition-out error.

Fast path: the conflict |Δv| does not depend on b, τ_I or P. A fit of only those runs the model once per
condition, keeps the conflict at every integration stage and redoes only the Hill function and the MSI
lag P/(τ_I s + 1)² per evaluation, with the kernel's own arithmetic (same numbers to ~1e-16 relative).
Fits that free any other gain run full batched simulations at every evaluation. For a MISC set the fast
path frees only b, K, β₁, β₂ (:data:`SYMPTOM_FIELDS`): the symptom stage is redone from stored stage
conflicts; stimuli given as :class:`~msdata.svc.stimuli.Stimuli` are then fitted as exposures.

The observed values are the set's output: incidences in [0, 100] % for an MSI set, MISC ratings in
[0, 10] for a MISC set (Inoue, Dang, Liu et al. 2025 fit b, K, β₁, β₂ per participant:
:data:`MISC_DEFAULT_FREE`). Bounds must lie in each field's valid range (e.g. b in (0, ∞) m/s², P in
(0, 100] %) and around the start value.

Intervals (``ci=True``): the 95 % **profile-likelihood** interval of θ_j is where the residual sum of
squares, the other free parameters re-fitted, stays below RSS_min·(1 + F(0.95; 1, k − p)/(k − p))
(k observations, p free parameters; the F form of the likelihood-ratio interval for least squares with
unknown error variance, :data:`CI_METHOD`). Leave-one-condition-out (``loo=True``): one re-fit per
condition, started from the fit; for exposures each exposure is a condition (leave-one-drive-out for a
participant's drives). The numerics are in :mod:`msdata.svc._fit_intervals`.

Losses (:data:`LOSSES`): ``"least_squares"`` (every observation weighs alike) or ``"binomial"`` (MSI sets
only): observation j is y_j % of n_j subjects, the deviance D = Σ 2 n_j [y ln(y/p) + (1−y) ln((1−y)/(1−p))]
(proportions) is minimised, so an incidence near 50 % from few subjects weighs less than one near 0 % or
from many. The intervals are then profile quasi-likelihood intervals (:data:`CI_METHOD_BINOMIAL`): the F
threshold on D, which scales the binomial's sampling spread by the dispersion φ̂ = D_min/(k − p) seen in
the misfit. With ``n_subjects=None`` (equal, unknown counts) the fit and its intervals do not depend on a
common count (D scales with it, the F threshold is relative), but no absolute deviance or dispersion is
reported.

The observations are treated as independent with equal variance. Time-course points of one condition
(ratings of one drive) are correlated, so for time courses the intervals are optimistic; the
leave-one-condition-out error removes whole conditions and is the honest measure of prediction.

>>> from msdata.svc.stimuli import vertical_sine_stimuli, predict_incidence
>>> s = vertical_sine_stimuli([0.2, 0.3, 0.5], [0.2, 0.3, 0.4], duration_s=600.0, dt_s=0.05)
>>> y = predict_incidence(s, get_msi_params("inoue2023", b_m_s2=0.8))[0]
>>> res = fit(s, y, params="inoue2023", free=["b"], loo=False)
>>> round(res.params.b_m_s2, 6), res.fast_path
(0.8, True)
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import ParameterError, QuantityError, describe
from msdata.svc._fit_intervals import (
    EXPOSURE_TOLERANCES,
    MSI_TOLERANCES,
    Profile,
    held_out_residuals,
    interval_end,
    intervals_of,
    leave_one_out,
    profile_intervals,
    solve,
)
from msdata.svc.exposures import (
    SYMPTOM_FIELDS,
    ExposureStimuli,
    compute_symptom_stages,
    make_exposure_stimuli,
    predict_exposures,
)
from msdata.svc.params import (
    PARAMETER_FIELDS,
    MISCParams,
    ModelParams,
    SVCParams,
    get_msi_params,
    get_params,
    range_text,
    ranges_of,
)
from msdata.svc.stimuli import (
    Stimuli,
    check_stimuli,
    compute_conflict_stages,
    predict_incidence,
)

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "CI_METHOD",
    "CI_METHOD_BINOMIAL",
    "DEFAULT_BOUNDS",
    "FREE_ALIASES",
    "LAG_FIELDS",
    "LOSSES",
    "MISC_DEFAULT_FREE",
    "OBSERVED_RANGE",
    "SYMPTOM_FIELDS",
    "FitResult",
    "PendingIntervals",
    "fit",
    "pending_end",
    "resolve_free",
    "with_intervals",
]

FloatArray = NDArray[np.float64]

FREE_ALIASES: Mapping[str, str] = MappingProxyType(
    {
        "b": "b_m_s2",
        "tau": "tau_s",
        "tau_d": "tau_d_s",
        "tau_a": "tau_a_s",
        "tau_I": "tau_I_s",
        "P": "P_pct",
        "beta1": "beta1_s",
        "beta2": "beta2_s",
    }
)
"""Short names accepted for free parameters (``"b"`` → ``"b_m_s2"``, ``"beta1"`` → ``"beta1_s"``, …)."""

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
        "K": (0.0, 100.0),
        "beta1_s": (1.0, 3600.0),
        "beta2_s": (1.0, 7200.0),
    }
)
"""Bounds used for a free parameter when none are given (units of the field; the MSI fields and the MISC
fields ``K``, ``beta1_s``, ``beta2_s``)."""

MISC_DEFAULT_FREE: tuple[str, ...] = ("b_m_s2", "K", "beta1_s", "beta2_s")
"""The free parameters of a MISC fit when none are given: b, K, β₁, β₂, as in Inoue, Dang, Liu et al.
(2025), who fit them per participant."""

OBSERVED_RANGE: Mapping[str, tuple[float, float, str]] = MappingProxyType(
    {"msi": (0.0, 100.0, "percentages"), "misc": (0.0, 10.0, "MISC ratings")}
)
"""Quantity → (lowest, highest, what) of the observed values a fit accepts."""
_OBSERVED_NAMES = {"msi": ("incidences", "incidence"), "misc": ("MISC ratings", "MISC rating")}

LAG_FIELDS: tuple[str, ...] = ("b_m_s2", "tau_I_s", "P_pct")
"""Fields that do not change the conflict |Δv|: a fit of only these takes the fast path."""


CI_METHOD = "profile likelihood, F threshold: RSS(θ) ≤ RSS_min·(1 + F(0.95; 1, k−p)/(k−p))"
CI_METHOD_BINOMIAL = (
    "profile quasi-likelihood of the binomial deviance, F threshold: "
    "D(θ) ≤ D_min·(1 + F(0.95; 1, k−p)/(k−p)),"
    " i.e. D(θ) − D_min ≤ φ̂·F(0.95; 1, k−p) with the dispersion φ̂ = D_min/(k−p) estimated from the misfit"
)

LOSSES = ("least_squares", "binomial")
"""What :func:`fit` minimises: ``"least_squares"`` (Σ (predicted − observed)², equal weights) or
``"binomial"`` (the binomial deviance of the observed incidences given the subjects per observation)."""


_UNITS = {"msi": ("pct", "percentage points"), "misc": ("misc", "MISC points")}


@dataclass(frozen=True, eq=False)
class FitResult:
    """Output of :func:`fit`: incidences in % for an MSI set, MISC ratings (0–10) for a MISC set.

    The observed, predicted and residual values and the RMSEs are in the unit of the set's output
    (``quantity``): percentage points for the MSI, MISC points for MISC. The ``*_pct`` names give them
    for an MSI fit only (a MISC fit raises :class:`~msdata.errors.QuantityError` there).

    Attributes
    ----------
    params
        The fitted set (named ``"<base>+fit(<fields>)"``).
    initial
        The set the fit started from.
    free
        Fitted fields (names of the set's fields, :data:`~msdata.svc.PARAMETER_FIELDS` or
        :data:`~msdata.svc.MISC_PARAMETER_FIELDS`).
    bounds
        Field → (lower, upper) used.
    ci
        Field → 95 % confidence interval (lower, upper) by profile likelihood (:data:`CI_METHOD`);
        an end equal to a bound means the interval is open there (``ci_open``).
    ci_open
        Field → (lower end at the bound?, upper end at the bound?).
    observed, predicted
        Observed and fitted values, (k,).
    residuals
        predicted − observed, (k,).
    rmse
        √mean(residuals²).
    loo_rmse
        Leave-one-condition-out RMSE: each condition (for exposures: each exposure, e.g. a drive; all its
        observations) predicted by a fit to the others; ``None`` when not computed.
    loo_residuals
        Those held-out residuals, (k,), or ``None``.
    loo_values
        Fitted values of each leave-one-out fit, (m, p) in ``free`` order, or ``None``.
    fast_path
        True when the conflict was computed once (MSI: only b, τ_I, P free; MISC: only b, K, β₁, β₂).
    method
        Integration method.
    n_evaluations
        Parameter sets evaluated (the whole batch of conditions each), including CI and LOO.
    success, message
        The main optimisation's status (scipy.optimize.least_squares).
    ci_method
        How the intervals were computed (:data:`CI_METHOD`, :data:`CI_METHOD_BINOMIAL`).
    loss
        What was minimised (:data:`LOSSES`).
    deviance, dispersion
        Binomial loss with subject counts only: the deviance D_min at the fit and the dispersion
        φ̂ = D_min/(k − p) (≈ 1 when binomial sampling explains the misfit; ≫ 1 when the misfit is
        structural, and then the intervals, scaled by φ̂, reflect that misfit, not sampling error);
        ``None`` otherwise (with equal, unknown counts only relative weights are known).
    pending
        With ``ci="later"``: what each end of the intervals needs (:class:`PendingIntervals`; ``ci`` is NaN
        until :func:`with_intervals`); ``None`` otherwise.
    """

    params: ModelParams
    initial: ModelParams
    free: tuple[str, ...]
    bounds: Mapping[str, tuple[float, float]]
    ci: Mapping[str, tuple[float, float]]
    ci_open: Mapping[str, tuple[bool, bool]]
    observed: FloatArray
    predicted: FloatArray
    residuals: FloatArray
    rmse: float
    loo_rmse: float | None
    loo_residuals: FloatArray | None
    loo_values: FloatArray | None
    fast_path: bool
    method: str
    n_evaluations: int
    success: bool
    message: str
    ci_method: str = CI_METHOD
    loss: str = "least_squares"
    deviance: float | None = None
    dispersion: float | None = None
    pending: PendingIntervals | None = field(default=None, repr=False)

    @property
    def quantity(self) -> Literal["msi", "misc"]:
        """``"msi"`` (values in %) or ``"misc"`` (MISC ratings), from the fitted set."""
        return self.params.quantity

    def _pct(self, value: Any, name: str) -> Any:
        if self.quantity != "msi":
            raise QuantityError(
                describe(
                    "this fit is of MISC ratings, not of incidences in %",
                    field=name,
                    expected="a fit of an MSI parameter set",
                    found=f"{self.params.name!r}, which predicts {self.quantity!r}",
                    fix=f"read .{name.removesuffix('_pct')}",
                )
            )
        return value

    @property
    def observed_pct(self) -> FloatArray:
        """Observed incidences, % (MSI fits only)."""
        return self._pct(self.observed, "observed_pct")

    @property
    def predicted_pct(self) -> FloatArray:
        """Fitted incidences, % (MSI fits only)."""
        return self._pct(self.predicted, "predicted_pct")

    @property
    def residuals_pct(self) -> FloatArray:
        """predicted − observed, percentage points (MSI fits only)."""
        return self._pct(self.residuals, "residuals_pct")

    @property
    def rmse_pct(self) -> float:
        """RMSE, percentage points (MSI fits only)."""
        return float(self._pct(self.rmse, "rmse_pct"))

    @property
    def loo_rmse_pct(self) -> float | None:
        """Leave-one-condition-out RMSE, percentage points (MSI fits only)."""
        return self._pct(self.loo_rmse, "loo_rmse_pct")

    @property
    def loo_residuals_pct(self) -> FloatArray | None:
        """Held-out residuals, percentage points (MSI fits only)."""
        return self._pct(self.loo_residuals, "loo_residuals_pct")

    def to_frame(self) -> pd.DataFrame:
        """One row per free parameter: ``parameter``, ``unit``, ``initial``, ``value``, ``ci_low``,
        ``ci_high`` (95 %), ``ci_low_open``, ``ci_high_open``, ``lower_bound``, ``upper_bound``."""
        import pandas as pd

        ranges = ranges_of(self.params)
        rows = []
        for name in self.free:
            lo, hi = self.ci[name]
            rows.append(
                {
                    "parameter": name,
                    "unit": ranges[name][3],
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
        """Plain JSON: the fitted set, values with 95 % intervals, RMSE and leave-one-out RMSE
        (``rmse_pct`` / ``loo_rmse_pct`` for an MSI fit, ``rmse_misc`` / ``loo_rmse_misc`` for MISC)."""

        def num(v: float | None) -> float | None:
            return None if v is None or not np.isfinite(v) else float(v)

        unit = _UNITS[self.quantity][0]
        ranges = ranges_of(self.params)
        return {
            "params": self.params.to_dict(),
            "initial": self.initial.name,
            "quantity": self.quantity,
            "free": list(self.free),
            "values": {
                k: {
                    "value": float(getattr(self.params, k)),
                    "unit": ranges[k][3],
                    "ci95": [num(self.ci[k][0]), num(self.ci[k][1])],
                    "ci_open": list(self.ci_open[k]),
                    "bounds": list(self.bounds[k]),
                }
                for k in self.free
            },
            "ci_method": self.ci_method,
            "loss": self.loss,
            "deviance": num(self.deviance),
            "dispersion": num(self.dispersion),
            f"rmse_{unit}": self.rmse,
            f"loo_rmse_{unit}": num(self.loo_rmse),
            "n_observations": int(self.observed.size),
            "fast_path": self.fast_path,
            "method": self.method,
            "n_evaluations": self.n_evaluations,
            "success": self.success,
        }


# ----------------------------------------------------------------------------------------- checks


def resolve_free(free: str | Iterable[str], fields: tuple[str, ...] = PARAMETER_FIELDS) -> tuple[str, ...]:
    """Free-parameter names: fields of the structure (``fields``: :data:`~msdata.svc.PARAMETER_FIELDS`,
    the default, or :data:`~msdata.svc.MISC_PARAMETER_FIELDS`) or their :data:`FREE_ALIASES`.

    >>> resolve_free(["b", "P_pct"])
    ('b_m_s2', 'P_pct')
    >>> resolve_free(["b", "K", "beta1", "beta2"], MISCParams.fields())
    ('b_m_s2', 'K', 'beta1_s', 'beta2_s')
    """
    names = [free] if isinstance(free, str) else list(free)
    out = [FREE_ALIASES.get(n, n) for n in names]
    unknown = [n for n, o in zip(names, out, strict=True) if o not in fields]
    if unknown or not out or len(set(out)) != len(out):
        aliases = {a: f for a, f in FREE_ALIASES.items() if f in fields}
        raise ParameterError(
            describe(
                "invalid free parameters",
                field="free",
                expected="one or more distinct names of "
                + ", ".join(fields)
                + " (or the aliases "
                + ", ".join(f"{a}={f}" for a, f in aliases.items())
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
    free: tuple[str, ...], bounds: Mapping[str, tuple[float, float]] | None, start: ModelParams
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
        rlo, incl, rhi, unit, _ = ranges_of(start)[name]
        valid = (lo >= rlo if incl else lo > rlo) and (rhi is None or hi <= rhi) and lo < hi
        if not valid:
            raise ParameterError(
                describe(
                    f"bounds of {name} outside its valid range",
                    field=f"bounds[{name!r}]",
                    expected=f"lower < upper, both within {range_text(name, start)} {unit}",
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


def _check_observed(
    stimuli: Stimuli | ExposureStimuli, observed: ArrayLike, n_free: int, quantity: str = "msi"
) -> FloatArray:
    lowest, highest, unit = OBSERVED_RANGE[quantity]
    what, one = _OBSERVED_NAMES[quantity]
    try:
        y = np.asarray(observed, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ParameterError(
            describe(f"observed {what} are not numeric", field="observed", found=str(exc))
        ) from None
    k = stimuli.n_observations
    if y.size != k:
        raise ParameterError(
            describe(
                f"observed {what} do not match the stimuli",
                field="observed",
                expected=f"{k} values, one per observation of the stimuli ({stimuli.n_conditions} "
                "conditions)",
                found=f"{y.size} values",
            )
        )
    ok = np.isfinite(y) & (y >= lowest) & (y <= highest)
    if not ok.all():
        bad = int(np.flatnonzero(~ok)[0])
        raise ParameterError(
            describe(
                f"observed {one} out of range",
                field=f"observed[{bad}]",
                expected=f"finite {unit} in [{lowest:g}, {highest:g}]",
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


class _ExposureModel:
    """:class:`_Model` for exposures with boundaries and any structure (fast path: a MISC set with only
    b, K, β₁, β₂ free: the symptom stage redone from stored stage conflicts)."""

    def __init__(
        self, stimuli: ExposureStimuli, base: ModelParams, free: tuple[str, ...], method: str, n_jobs: int
    ) -> None:
        self.stimuli, self.base, self.free, self.method, self.n_jobs = stimuli, base, free, method, n_jobs
        self.fast = isinstance(base, MISCParams) and set(free) <= set(SYMPTOM_FIELDS)
        self.stages = (
            compute_symptom_stages(stimuli, base, method=method)  # type: ignore[arg-type]
            if self.fast
            else None
        )
        self.n_evaluations = 0

    def params_at(self, x: FloatArray, name: str | None = None) -> ModelParams:
        changes: dict[str, Any] = {f: float(v) for f, v in zip(self.free, x, strict=True)}
        return self.base.replace(**changes, name=name or self.base.name)

    def predict(self, X: FloatArray) -> FloatArray:
        X = np.atleast_2d(X)
        self.n_evaluations += X.shape[0]
        if self.stages is not None:
            rows = np.empty((X.shape[0], len(SYMPTOM_FIELDS)))
            for i, x in enumerate(X):
                vals = dict(zip(self.free, x, strict=True))
                rows[i] = [vals.get(f, getattr(self.base, f)) for f in SYMPTOM_FIELDS]
            return self.stages.output(rows, n_jobs=self.n_jobs)
        sets = [self.params_at(x, name=f"eval{i}") for i, x in enumerate(X)]
        return predict_exposures(self.stimuli, sets, method=self.method)  # type: ignore[arg-type]


class _Deviance:
    """A model's incidences as signed binomial deviance residuals, a model whose target is 0.

    r_j = sign(p_j − y_j)·√(2 n_j [y_j ln(y_j/p_j) + (1 − y_j) ln((1 − y_j)/(1 − p_j))]) with the predicted
    p and observed y as proportions (MSI/100, incidence/100), 0·ln 0 = 0 and p kept within
    [1e-9, 1 − 1e-9]. Σ r² is the deviance D (twice the log-likelihood ratio against the saturated
    model), so least squares on r is the binomial maximum likelihood; r is elementwise, so the masks of
    the profiles and of leave-one-out select observations as for plain residuals."""

    def __init__(self, model: _Model | _ExposureModel, observed_pct: FloatArray, n: FloatArray) -> None:
        self.model, self.stimuli, self.fast = model, model.stimuli, model.fast
        self.y, self.n = observed_pct / 100.0, n

    @property
    def n_evaluations(self) -> int:
        return self.model.n_evaluations

    def params_at(self, x: FloatArray, name: str | None = None) -> ModelParams:
        return self.model.params_at(x, name=name)

    def residuals(self, predicted_pct: FloatArray) -> FloatArray:
        p = np.clip(predicted_pct / 100.0, 1e-9, 1.0 - 1e-9)
        y = self.y
        with np.errstate(divide="ignore", invalid="ignore"):
            events = np.where(y > 0.0, y * np.log(y / p), 0.0)
            others = np.where(y < 1.0, (1.0 - y) * np.log((1.0 - y) / (1.0 - p)), 0.0)
        d = 2.0 * self.n * np.maximum(events + others, 0.0)
        return np.asarray(np.sign(p - y) * np.sqrt(d))

    def predict(self, X: FloatArray) -> FloatArray:
        return self.residuals(self.model.predict(X))


def _check_loss(loss: str, n_subjects: ArrayLike | None, quantity: str, k: int) -> FloatArray | None:
    """The binomial weights n per observation ((k,), 1 each when ``n_subjects`` is None), or None for
    least squares; ParameterError for an unknown loss, a binomial MISC fit or bad subject counts."""
    if loss not in LOSSES:
        raise ParameterError(
            describe("unknown loss", field="loss", expected=" or ".join(map(repr, LOSSES)), found=repr(loss))
        )
    if loss == "least_squares":
        if n_subjects is not None:
            raise ParameterError(
                describe(
                    "subject counts are used only by the binomial loss",
                    field="n_subjects",
                    expected="None with loss='least_squares'",
                    found="counts",
                    fix="pass loss='binomial'",
                )
            )
        return None
    if quantity != "msi":
        raise ParameterError(
            describe(
                "the binomial loss is for incidences (a share of subjects), not MISC ratings",
                field="loss",
                expected="'least_squares' for a MISC set",
                found="'binomial'",
            )
        )
    if n_subjects is None:
        return np.ones(k)
    try:
        arr = np.asarray(n_subjects, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ParameterError(
            describe("subject counts are not numeric", field="n_subjects", found=str(exc))
        ) from None
    n = np.full(k, float(arr)) if arr.ndim == 0 else arr.reshape(-1)
    if n.size != k or not (np.isfinite(n) & (n > 0)).all():
        raise ParameterError(
            describe(
                "bad subject counts for the binomial loss",
                field="n_subjects",
                expected=f"one positive number, or {k} (one per observation)",
                found=f"{n.size} values, {int(np.sum(~(np.isfinite(n) & (n > 0))))} not positive",
            )
        )
    return np.array(n)


def _as_exposures(stimuli: Stimuli) -> ExposureStimuli:
    """Stimuli (each started at the rest equilibrium of its first specific-force sample, no rest after)
    as exposures, so that any structure can be fitted to them."""
    m = stimuli.n_conditions
    w = [stimuli.omega[i] for i in stimuli.omega_index()]
    times = [stimuli.t[stimuli.obs_index[stimuli.obs_condition == i]] for i in range(m)]
    return make_exposure_stimuli(
        [stimuli.t] * m, w, list(stimuli.f), g0=stimuli.f[:, 0], rest_f=stimuli.f[:, -1],
        obs_times_s=times, rest_s=0.0, labels=stimuli.labels,
    )  # fmt: skip


# --------------------------------------------------------------------------------------------- fit


def fit(
    stimuli: Stimuli | ExposureStimuli,
    observed: ArrayLike,
    params: str | ModelParams | Mapping[str, Any] = "inoue2023",
    free: str | Iterable[str] | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    *,
    method: Literal["rk4", "euler"] = "rk4",
    n_jobs: int = -1,
    ci: bool | Literal["later"] = True,
    loo: bool = True,
    loss: str = "least_squares",
    n_subjects: ArrayLike | None = None,
) -> FitResult:
    """Fit chosen SVC parameters to observed incidences or MISC ratings by bounded least squares
    (``scipy.optimize.least_squares``, trust-region reflective, batched forward-difference Jacobian),
    starting from ``params``. The module's text tells the fast paths, the intervals and the losses.

    Parameters
    ----------
    stimuli
        :class:`~msdata.svc.stimuli.Stimuli` (each condition from the rest equilibrium of its first
        sample, no rest) or :class:`~msdata.svc.exposures.ExposureStimuli` (exposures with boundaries).
    observed
        One value per observation, (k,), in the stimuli's order: incidences in [0, 100] % (MSI set) or
        MISC ratings in [0, 10] (MISC set).
    params
        Start set (name, :class:`~msdata.svc.SVCParams`, :class:`~msdata.svc.MISCParams` or mapping).
    free, bounds
        Fields to fit (the set's fields or :data:`FREE_ALIASES`; default b, or :data:`MISC_DEFAULT_FREE`
        for a MISC set) and field → (lower, upper) in its unit (default :data:`DEFAULT_BOUNDS`).
    method, n_jobs
        ``"rk4"`` (default) or ``"euler"``; threads, -1 = all cores.
    ci, loo
        Compute the 95 % profile-likelihood intervals (``"later"``: not now, the result's ``pending``
        holds what each end needs: :func:`pending_end` computes one, anywhere, and
        :func:`with_intervals` the result with them, identical to ``ci=True``'s); the
        leave-one-condition-out RMSE.
    loss, n_subjects
        :data:`LOSSES`; the subjects per observation of the binomial loss (one number or (k,), ``None``:
        equal, unknown counts).

    Returns
    -------
    FitResult

    Raises
    ------
    ParameterError
        Unknown set, free parameter or loss; bounds outside the valid range or not around the start;
        observed values not one per observation or out of range; k not above the free parameters.
    """
    start = get_params(params)
    stim = _prepared(stimuli, start)
    names = resolve_free(_default_free(start) if free is None else free, start.fields())
    y = _check_observed(stim, observed, len(names), start.quantity)
    weights = _check_loss(loss, n_subjects, start.quantity, y.size)
    bd = _check_bounds(names, bounds, start)
    model = _make_model(stim, start, names, method, n_jobs)
    return _estimate(model, start, y, weights, bd, ci=ci, loo=loo, loss=loss, counted=n_subjects is not None)


def _default_free(start: ModelParams) -> tuple[str, ...]:
    return MISC_DEFAULT_FREE if isinstance(start, MISCParams) else ("b_m_s2",)


def _prepared(stimuli: Stimuli | ExposureStimuli, start: ModelParams) -> Stimuli | ExposureStimuli:
    """Exposures as given; checked stimuli, as exposures for a MISC set."""
    if isinstance(stimuli, ExposureStimuli):
        return stimuli
    stim = check_stimuli(stimuli)
    return _as_exposures(stim) if isinstance(start, MISCParams) else stim


def _make_model(
    stim: Stimuli | ExposureStimuli, start: ModelParams, names: tuple[str, ...], method: str, n_jobs: int
) -> _Model | _ExposureModel:
    if isinstance(stim, ExposureStimuli):
        return _ExposureModel(stim, start, names, method, n_jobs)
    return _Model(stim, get_msi_params(start), names, method, n_jobs)


def _estimate(
    model: _Model | _ExposureModel,
    start: ModelParams,
    y: FloatArray,
    weights: FloatArray | None,
    bd: dict[str, tuple[float, float]],
    *,
    ci: bool | Literal["later"],
    loo: bool,
    loss: str,
    counted: bool,
) -> FitResult:
    """The fit, its intervals and leave-one-out on a checked problem (``counted``: subject counts given)."""
    names = model.free
    lo = np.array([bd[n][0] for n in names])
    hi = np.array([bd[n][1] for n in names])
    tols = EXPOSURE_TOLERANCES if isinstance(model, _ExposureModel) else MSI_TOLERANCES
    target: _Model | _ExposureModel | _Deviance = model if weights is None else _Deviance(model, y, weights)
    y_fit = y if weights is None else np.zeros_like(y)
    x0 = np.array([float(getattr(start, n)) for n in names])
    everything = np.ones(y.size, dtype=bool)
    x_hat, rss, J, res = solve(target.predict, y_fit, everything, x0, lo, hi, tol=tols.fit)
    pred = model.predict(x_hat[None])[0]
    later = isinstance(ci, str) and ci == "later"
    prof = Profile(target.predict, y_fit, x_hat, rss, J, lo, hi, tols=tols) if ci else None
    if prof is not None and not later:
        cis, opens = profile_intervals(prof)
    else:
        cis, opens = [(float("nan"), float("nan"))] * len(names), [(False, False)] * len(names)
    loo_res = loo_vals = None
    if loo and np.unique(model.stimuli.obs_condition).size > 1:
        loo_res, loo_vals = leave_one_out(target, y_fit, x_hat, J, lo, hi, tols)
        if weights is not None:
            loo_res = held_out_residuals(model, y, loo_vals)
    counted = weights is not None and counted
    return FitResult(
        params=model.params_at(x_hat, name=f"{start.name}+fit({','.join(names)})"),
        initial=start,
        free=names,
        bounds=MappingProxyType(bd),
        ci=MappingProxyType(dict(zip(names, cis, strict=True))),
        ci_open=MappingProxyType(dict(zip(names, opens, strict=True))),
        observed=y,
        predicted=pred,
        residuals=pred - y,
        rmse=float(np.sqrt(np.mean((pred - y) ** 2))),
        loo_rmse=None if loo_res is None else float(np.sqrt(np.mean(loo_res**2))),
        loo_residuals=loo_res,
        loo_values=loo_vals,
        fast_path=model.fast,
        method=model.method,
        n_evaluations=model.n_evaluations,
        success=bool(res.success),
        message=str(res.message),
        ci_method=CI_METHOD if weights is None else CI_METHOD_BINOMIAL,
        loss=loss,
        deviance=rss if counted else None,
        dispersion=rss / (y.size - len(names)) if counted else None,
        pending=PendingIntervals(target, prof) if later and prof is not None else None,
    )


@dataclass(frozen=True, eq=False)
class PendingIntervals:
    """The intervals of a fit made with ``ci="later"``: its model (``target``, which travels with it to
    another process) and the :class:`~msdata.svc._fit_intervals.Profile` of every end."""

    target: _Model | _ExposureModel | _Deviance
    profile: Profile

    @property
    def ends(self) -> list[tuple[int, float]]:
        """Every end, ``(parameter index, direction)``, in the order :func:`with_intervals` takes them."""
        return self.profile.ends


def pending_end(pending: PendingIntervals, j: int, direction: float) -> tuple[float, bool, int]:
    """One end of a pending interval (parameter ``j``, ``direction`` −1 low, +1 high): (θ, open?, the
    parameter sets it evaluated); independent of the other ends, so any process may compute it."""
    before = pending.target.n_evaluations
    end, is_open = interval_end(pending.profile, j, direction)
    return end, is_open, pending.target.n_evaluations - before


def with_intervals(result: FitResult, ends: list[tuple[float, bool, int]]) -> FitResult:
    """The result of a fit made with ``ci="later"`` completed with every end of its intervals
    (:func:`pending_end`, in the order of :attr:`PendingIntervals.ends`): identical to ``ci=True``'s."""
    if result.pending is None or len(ends) != len(result.pending.ends):
        raise ParameterError(
            describe(
                "the intervals do not match the fit",
                field="ends",
                expected=f"{len(result.pending.ends) if result.pending else 0} ends of a fit with ci='later'",
                found=f"{len(ends)} ends" + ("" if result.pending else " for a fit with nothing pending"),
            )
        )
    cis, opens = intervals_of([(e, o) for e, o, _ in ends])
    return replace(
        result,
        ci=MappingProxyType(dict(zip(result.free, cis, strict=True))),
        ci_open=MappingProxyType(dict(zip(result.free, opens, strict=True))),
        n_evaluations=result.n_evaluations + sum(n for _, _, n in ends),
        pending=None,
    )
