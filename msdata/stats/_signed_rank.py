"""Wilcoxon signed-rank test for paired samples, in the convention of the paper (Wada et al.).

The statistic, its tie-corrected normal approximation and the zero handling are computed here from the
ranks (``scipy.stats.rankdata``); the exact / permutation p-value comes from ``scipy.stats.wilcoxon``
the effect size RBC and the unpaired CLES from ``pingouin.wilcoxon``; the paired effect size (the share of
positive differences) is counted here. See ``docs/stats.md``.

The convention
--------------
What :func:`wilcoxon` computes (its options: :class:`WilcoxonOptions`; its columns:
:data:`WILCOXON_COLUMNS`).

With d_i = x_i − y_i, zeros removed (``"wilcox"``), n non-zero pairs and average ranks R_i of
|d_i| (Wilcoxon 1945; Siegel & Castellan 1988, §5.4):

- T⁺ = Σ_{d_i>0} R_i, T⁻ = Σ_{d_i<0} R_i, T⁺ + T⁻ = n(n+1)/2;
- μ = n(n+1)/4, σ = √(n(n+1)(2n+1)/24 − Σ(t³−t)/48), t = sizes of groups of tied |d|;
- z = (T⁺ − μ)/σ; p = 2Φ(−|z|) two-sided, 1 − Φ(z) greater, Φ(z) less;
- r = |z|/√n (Rosenthal's r, with n the number of pairs ranked).

``"pratt"`` (Pratt 1959) ranks all N = n_pairs pairs, zeros included, and drops the zeros' ranks:
μ = (N(N+1) − n₀(n₀+1))/4, σ² = (N(N+1)(2N+1) − n₀(n₀+1)(2n₀+1))/24 − Σ'(t³−t)/48 (n₀ zeros, Σ'
over non-zero tie groups; Cureton 1967). ``"zsplit"`` ranks all N pairs and adds half of the zeros'
ranks to T⁺ and half to T⁻: μ = N(N+1)/4, σ² = N(N+1)(2N+1)/24 − Σ(t³−t)/48 over all tie groups.
These moments are SciPy's.

``p_exact`` is ``scipy.stats.wilcoxon(..., method="exact")`` (the exact null distribution of T⁺)
when |d| has no ties and no zeros are ranked (and n ≤ 200); otherwise SciPy's permutation test
(``method=scipy.stats.PermutationMethod(...)``), which is exact when it enumerates all 2ⁿ sign
flips. For ``"wilcox"`` the zeros are removed before, so they do not force the permutation test.

Effect sizes, all in the x-over-y direction whatever ``alternative`` is:

- ``share_positive`` = (n₊ + ½·n₀)/N over the N = ``n_pairs`` complete pairs, n₊ of them with
  d > 0 and n₀ with d = 0 (a zero difference counts half: neither member exceeds the other), so
  that swapping x and y gives 1 − ``share_positive``; whatever ``zero_method``. The paired
  "probability of superiority" (Grissom & Kim 2012): the share of the pairs in which x exceeds y.
- RBC = (T⁺ − T⁻)/(T⁺ + T⁻), the matched-pairs rank-biserial correlation over the ranked
  differences (Kerby 2014), from ``pingouin.wilcoxon(x, y, alternative="two-sided")``.
- ``cles_unpaired`` = P(X > Y) + ½P(X = Y) over all N² combinations of an x with a y, paired or
  not (Vargha & Delaney 2000; pingouin's ``CLES``). It ignores the pairing: it compares the two
  samples' distributions (e.g. 0.22 where all six paired differences are negative, since the
  participants differ more among themselves than the roles within a participant). Use
  ``share_positive`` for the paired question.

References
----------
.. [1] Wilcoxon, F. (1945). Individual comparisons by ranking methods. Biometrics Bulletin 1(6),
   80–83.
.. [2] Siegel, S. & Castellan, N. J. (1988). Nonparametric Statistics for the Behavioral
   Sciences, 2nd ed., McGraw-Hill, §5.4 (the Wilcoxon signed ranks test, ties and zeros).
.. [3] Pratt, J. W. (1959). Remarks on zeros and ties in the Wilcoxon signed rank procedures.
   JASA 54(287), 655–667. Cureton, E. E. (1967). The normal approximation to the signed-rank
   sampling distribution when zero differences are present. JASA 62(319), 1068–1069.
.. [4] Kerby, D. S. (2014). The simple difference formula: an approach to teaching
   nonparametric correlation. Comprehensive Psychology 3, 11.IT.3.1. Grissom, R. J. & Kim, J. J.
   (2012). Effect Sizes for Research, 2nd ed., Routledge, §5 (dependent groups).
.. [5] Vallat, R. (2018). Pingouin: statistics in Python. JOSS 3(31), 1026 (``pingouin.wilcoxon``).
.. [6] Virtanen, P. et al. (2020). SciPy 1.0. Nature Methods 17, 261–272
   (``scipy.stats.wilcoxon``).

Examples
--------
x exceeds y in all six pairs of :func:`wilcoxon`'s example (``share_positive`` = 1), although an x
exceeds a y in only 25 of the 36 unpaired combinations (one tie, 6.0 = 6.0, counts half:
``cles_unpaired`` = 25.5/36):

>>> res = wilcoxon([5.1, 6.0, 7.2, 8.5, 9.9, 4.4], [4.0, 5.8, 7.1, 7.0, 6.0, 4.1])
>>> int(res.n_positive[0]), float(res.share_positive[0]), round(float(res.cles_unpaired[0]), 4)
(6, 1.0, 0.7083)
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from msdata.errors import DataQualityError, Finding, ParameterError, describe
from msdata.findings import Code

__all__ = [
    "ALTERNATIVES",
    "NAN_POLICIES",
    "WILCOXON_COLUMNS",
    "ZERO_METHODS",
    "WilcoxonOptions",
    "wilcoxon",
    "wilcoxon_test",
]

Alternative = Literal["two-sided", "greater", "less"]
ZeroMethod = Literal["wilcox", "pratt", "zsplit"]
NanPolicy = Literal["omit", "raise"]

ALTERNATIVES: tuple[str, ...] = ("two-sided", "greater", "less")
ZERO_METHODS: tuple[str, ...] = ("wilcox", "pratt", "zsplit")
NAN_POLICIES: tuple[str, ...] = ("omit", "raise")

WILCOXON_COLUMNS: tuple[str, ...] = (
    "x_label",
    "y_label",
    "n",
    "zeros",
    "n_pairs",
    "nan_dropped",
    "n_ranked",
    "T_plus",
    "T_minus",
    "mu_T",
    "sigma_T",
    "z",
    "p",
    "p_exact",
    "p_exact_method",
    "disagree",
    "r",
    "rbc",
    "n_positive",
    "n_negative",
    "share_positive",
    "cles_unpaired",
    "mean_x",
    "mean_y",
    "median_diff",
    "alternative",
    "zero_method",
    "correction",
    "alpha",
    "findings",
)
"""Columns of the one-row frame returned by :func:`wilcoxon`, in order: the labels, ``n`` (non-zero
pairs), ``zeros`` (zero differences, the paper's "ties"), ``n_pairs`` (complete pairs used, zeros
included), ``nan_dropped``, ``n_ranked`` (pairs entering the ranking: ``n`` for ``"wilcox"``, ``n_pairs``
otherwise), ``T_plus``, ``T_minus`` (rank sums of positive / negative d), ``mu_T``, ``sigma_T`` (null mean
and tie-corrected SD of T⁺), ``z`` (signed: > 0 when x tends to exceed y), ``p`` (normal
approximation), ``p_exact`` and ``p_exact_method`` (``"exact"``, ``"permutation_exact"`` or
``"permutation_mc"``), ``disagree`` (``p`` and ``p_exact`` on opposite sides of ``alpha``),
``r`` = |z|/√n_ranked, ``rbc`` (matched-pairs rank-biserial correlation), ``n_positive`` /
``n_negative`` (pairs with d > 0 / d < 0), ``share_positive`` (the paired effect size: (n_positive +
½·zeros)/n_pairs), ``cles_unpaired`` (pingouin's CLES, which ignores the pairing), ``mean_x``,
``mean_y``, ``median_diff`` (median of d over the ``n_pairs`` pairs), the options used
(:class:`WilcoxonOptions`), and ``findings`` (data-quality findings as text, ``""`` when none)."""

_EXACT_MAX_N = 200  # SciPy's exact null distribution is cheap up to a few hundred pairs
FloatArray = NDArray[np.float64]


# ---------------------------------------------------------------------------------------- validation
def _check_choice(name: str, value: object, choices: Sequence[str]) -> None:
    if not isinstance(value, str) or value not in choices:
        raise ParameterError(
            describe(
                "invalid option",
                field=name,
                expected=" / ".join(repr(c) for c in choices),
                found=repr(value),
            )
        )


def _as_vector(values: ArrayLike, label: str) -> FloatArray:
    """1-D float64 array of ``values``; clear errors for non-numeric or multi-dimensional input."""
    if isinstance(values, pd.DataFrame):
        raise ParameterError(
            describe(
                "sample is a table, not a vector",
                field=label,
                expected="a 1-D sequence of numbers (one value per pair)",
                found=f"DataFrame with columns {list(values.columns)}",
                fix="pass one column, e.g. df['rms_head_roll_deg']",
            )
        )
    raw = np.asarray(values.to_numpy() if isinstance(values, pd.Series) else values)
    if raw.ndim != 1:
        raise ParameterError(
            describe(
                "sample is not one-dimensional",
                field=label,
                expected="a 1-D sequence of numbers (one value per pair)",
                found=f"shape {raw.shape}",
            )
        )
    if raw.dtype.kind == "b":
        raise ParameterError(
            describe("sample is boolean", field=label, expected="numbers", found="True/False values")
        )
    if raw.dtype.kind in "iuf":
        return raw.astype(np.float64)
    if raw.dtype.kind != "O":  # strings, dates ...: inspect the original elements
        raw = np.asarray(values.to_numpy() if isinstance(values, pd.Series) else values, dtype=object)
    out = np.empty(raw.size, dtype=np.float64)
    for i, v in enumerate(raw):
        if v is None or (isinstance(v, float) and math.isnan(v)) or v is pd.NA:
            out[i] = np.nan
            continue
        if isinstance(v, bool | np.bool_) or not isinstance(v, int | float | np.integer | np.floating):
            raise ParameterError(
                describe(
                    "sample is not numeric",
                    field=label,
                    expected="numbers (NaN marks a missing value)",
                    found=f"{v!r} ({type(v).__name__}) at position {i}",
                )
            )
        out[i] = float(v)
    return out


def _tie_sizes(a: FloatArray) -> FloatArray:
    """Sizes t of the groups of equal values in ``a`` (each value once)."""
    if a.size == 0:
        return np.zeros(0)
    _, counts = np.unique(a, return_counts=True)
    return counts.astype(np.float64)


# ---------------------------------------------------------------------------------------- the test
@dataclass(frozen=True)
class WilcoxonOptions:
    """The options of one signed-rank test (:func:`wilcoxon`), checked when made: one typed object from
    the comparisons (``**options`` of :func:`~msdata.stats.compare_roles` ...) to the test.

    Attributes
    ----------
    alternative
        ``"two-sided"`` (the paper), ``"greater"`` (H1: x tends to exceed y) or ``"less"``.
    correction
        Continuity correction of the normal approximation (default ``False``, as the paper):
        z = (T⁺ − μ − s·½)/σ with s = sign(T⁺ − μ) two-sided, +1 greater, −1 less (SciPy's rule).
    zero_method
        Treatment of zero differences: ``"wilcox"`` (drop them; the paper), ``"pratt"`` (rank them,
        then drop their ranks; Cureton's moments) or ``"zsplit"`` (rank them, split their ranks
        equally between T⁺ and T⁻).
    alpha
        Level at which ``disagree`` compares ``p`` and ``p_exact``; in (0, 1).
    nan_policy
        ``"omit"``: drop every pair with a NaN in x or y and count them (``nan_dropped`` and a
        finding); ``"raise"``: raise :class:`~msdata.errors.DataQualityError` naming the positions.
    n_resamples, seed
        Permutation test used for ``p_exact`` when |d| has ties or zeros: all 2ⁿ sign flips are
        enumerated when 2ⁿ ≤ ``n_resamples``, else ``n_resamples`` random flips with generator
        ``numpy.random.default_rng(seed)``.

    Raises
    ------
    ParameterError
        An unknown choice, a ``correction`` that is not a bool, ``alpha`` outside (0, 1) or
        ``n_resamples`` < 1.

    >>> WilcoxonOptions(alternative="less").zero_method
    'wilcox'
    """

    alternative: Alternative = "two-sided"
    correction: bool = False
    zero_method: ZeroMethod = "wilcox"
    alpha: float = 0.05
    nan_policy: NanPolicy = "omit"
    n_resamples: int = 9999
    seed: int = 0

    def __post_init__(self) -> None:
        _check_options(
            self.alternative, self.zero_method, self.nan_policy, self.correction, self.alpha, self.n_resamples
        )


def wilcoxon(
    x: ArrayLike,
    y: ArrayLike,
    *,
    alternative: Alternative = "two-sided",
    correction: bool = False,
    zero_method: ZeroMethod = "wilcox",
    alpha: float = 0.05,
    nan_policy: NanPolicy = "omit",
    x_label: str = "x",
    y_label: str = "y",
    n_resamples: int = 9999,
    seed: int = 0,
) -> pd.DataFrame:
    """Wilcoxon signed-rank test of paired samples ``x`` and ``y`` (differences d = x − y).

    Parameters
    ----------
    x, y
        Paired values, 1-D, same length; pair i is ``(x[i], y[i])`` (by position: two pandas Series
        must carry the same index). Any unit, the same for both.
    alternative, correction, zero_method, alpha, nan_policy, n_resamples, seed
        The options of the test, each described in :class:`WilcoxonOptions`.
    x_label, y_label
        Names of the two samples, copied into the result (e.g. ``"driver"``, ``"passenger"``).

    Returns
    -------
    pandas.DataFrame
        One row, columns :data:`WILCOXON_COLUMNS` (each described there; the findings as text).

    Raises
    ------
    ParameterError
        Unknown option, samples of different lengths, non-numeric, boolean or multi-dimensional input.
    DataQualityError
        Infinite values, NaN with ``nan_policy="raise"``, or fewer than 2 non-zero differences left.

    Notes
    -----
    The formulas, the choice of the exact p, the effect sizes and the references are in the
    convention of :mod:`msdata.stats._signed_rank` (and ``docs/stats.md``).

    Examples
    --------
    Six pairs, all differences positive (T⁻ = 0): the paper's z = 2.20, p = 0.028, r = 0.898.

    >>> res = wilcoxon([5.1, 6.0, 7.2, 8.5, 9.9, 4.4], [4.0, 5.8, 7.1, 7.0, 6.0, 4.1],
    ...                x_label="passenger", y_label="driver")
    >>> int(res.n[0]), int(res.zeros[0]), float(res.T_plus[0]), float(res.T_minus[0])
    (6, 0, 21.0, 0.0)
    >>> print(f"{res.z[0]:.4f} {res.p[0]:.4f} {res.r[0]:.4f} {res.p_exact[0]:.5f}")
    2.2014 0.0277 0.8987 0.03125
    >>> res.p_exact_method[0], bool(res.disagree[0])
    ('exact', False)
    """
    options = WilcoxonOptions(alternative, correction, zero_method, alpha, nan_policy, n_resamples, seed)
    res, findings = wilcoxon_test(x, y, options, x_label=x_label, y_label=y_label)
    res["findings"] = "; ".join(str(f) for f in findings)
    return res


def wilcoxon_test(
    x: ArrayLike,
    y: ArrayLike,
    options: WilcoxonOptions | None = None,
    *,
    x_label: str = "x",
    y_label: str = "y",
) -> tuple[pd.DataFrame, list[Finding]]:
    """:func:`wilcoxon` with its options as one :class:`WilcoxonOptions` (default: the paper's) and its
    findings as :class:`~msdata.errors.Finding` objects (severity kept) instead of text in the
    ``findings`` column (which is ``""`` here)."""
    opts = WilcoxonOptions() if options is None else options
    xv, yv, nan_dropped, findings = _paired(x, y, x_label, y_label, opts.nan_policy)
    d = xv - yv
    zeros = int((d == 0).sum())
    _check_enough(d, zeros, nan_dropped, x_label, y_label)
    source = f"wilcoxon {x_label} vs {y_label}"
    if zeros:
        how = "dropped" if opts.zero_method == "wilcox" else f"kept ({opts.zero_method!r})"
        findings.append(
            Code.ZERO_DIFFERENCES.finding(f"{zeros} zero difference(s) {how}", count=zeros, source=source)
        )
    rs = _rank_sums(d, opts.zero_method)
    z, p = _normal_p(rs, opts.correction, opts.alternative)
    p_exact, method_name = _exact_p(rs, opts.zero_method, opts.alternative, opts.n_resamples, opts.seed)
    disagree = bool((p < opts.alpha) != (p_exact < opts.alpha))
    if disagree:
        msg = (
            f"normal-approximation p = {p:.4g} and {method_name} p = {p_exact:.4g} fall on opposite sides "
            f"of alpha = {opts.alpha:g} (n = {rs.n}); report the exact p"
        )
        findings.append(Code.EXACT_AND_NORMAL_DISAGREE.finding(msg, source=source))
    tests = {"z": float(z), "p": p, "p_exact": p_exact, "p_exact_method": method_name, "disagree": disagree}
    row = _result_row(xv, yv, rs, tests, opts, nan_dropped)
    return pd.DataFrame(
        [{"x_label": x_label, "y_label": y_label, **row}], columns=list(WILCOXON_COLUMNS)
    ), findings


def _result_row(
    xv: FloatArray,
    yv: FloatArray,
    rs: _RankSums,
    tests: dict[str, Any],
    opts: WilcoxonOptions,
    nan_dropped: int,
) -> dict[str, Any]:
    """The columns of :data:`WILCOXON_COLUMNS` after the labels: counts, rank sums, the ``tests`` (z, p,
    exact p ...), the effect sizes, the means and the options used."""
    d = xv - yv
    zeros = int((d == 0).sum())
    rbc, cles = _effect_sizes(xv, yv)
    n_pos, n_neg = int((d > 0).sum()), int((d < 0).sum())
    return {
        "n": rs.n,
        "zeros": zeros,
        "n_pairs": int(xv.size),
        "nan_dropped": nan_dropped,
        "n_ranked": rs.n_ranked,
        "T_plus": rs.t_plus,
        "T_minus": rs.t_minus,
        "mu_T": rs.mu,
        "sigma_T": rs.sigma,
        **tests,
        "r": abs(tests["z"]) / math.sqrt(rs.n_ranked),
        "rbc": rbc,
        "n_positive": n_pos,
        "n_negative": n_neg,
        "share_positive": (n_pos + 0.5 * zeros) / float(xv.size),
        "cles_unpaired": cles,
        "mean_x": float(np.mean(xv)),
        "mean_y": float(np.mean(yv)),
        "median_diff": float(np.median(d)),
        "alternative": opts.alternative,
        "zero_method": opts.zero_method,
        "correction": bool(opts.correction),
        "alpha": float(opts.alpha),
        "findings": "",
    }


# ---------------------------------------------------------------------------------------- steps
def _check_options(
    alternative: Any, zero_method: Any, nan_policy: Any, correction: Any, alpha: Any, n_resamples: Any
) -> None:
    """Every option of :class:`WilcoxonOptions` but ``seed`` checked, in this order."""
    _check_choice("alternative", alternative, ALTERNATIVES)
    _check_choice("zero_method", zero_method, ZERO_METHODS)
    _check_choice("nan_policy", nan_policy, NAN_POLICIES)
    if not isinstance(correction, bool | np.bool_):
        raise ParameterError(
            describe("invalid option", field="correction", expected="True or False", found=repr(correction))
        )
    if not isinstance(alpha, int | float) or not 0.0 < float(alpha) < 1.0:
        raise ParameterError(
            describe("invalid significance level", field="alpha", expected="0 < alpha < 1", found=repr(alpha))
        )
    if not isinstance(n_resamples, int | np.integer) or n_resamples < 1:
        raise ParameterError(
            describe(
                "invalid option", field="n_resamples", expected="a positive integer", found=repr(n_resamples)
            )
        )


def _paired(
    x: ArrayLike, y: ArrayLike, x_label: str, y_label: str, nan_policy: str
) -> tuple[FloatArray, FloatArray, int, list[Finding]]:
    """The complete pairs as float vectors, the count of pairs dropped for NaN, and the findings."""
    _check_same_index(x, y, x_label, y_label)
    xv, yv = _finite_pairs(x, y, x_label, y_label)
    return _drop_nan_pairs(xv, yv, x_label, y_label, nan_policy)


def _check_same_index(x: ArrayLike, y: ArrayLike, x_label: str, y_label: str) -> None:
    """Two Series of the same length must carry the same index: pairs are matched by position."""
    if (
        isinstance(x, pd.Series)
        and isinstance(y, pd.Series)
        and len(x) == len(y)
        and not x.index.equals(y.index)
    ):
        raise ParameterError(
            describe(
                "paired Series carry different indexes",
                field=f"{x_label}/{y_label}",
                expected="the same index (pairs are matched by position)",
                found=f"{list(x.index[:5])}... vs {list(y.index[:5])}...",
                fix="align them first (x, y = x.align(y, join='inner')) or pass .to_numpy()",
            )
        )


def _finite_pairs(x: ArrayLike, y: ArrayLike, x_label: str, y_label: str) -> tuple[FloatArray, FloatArray]:
    """Both samples as float vectors of the same length, without infinite values (NaN allowed)."""
    xv, yv = _as_vector(x, x_label), _as_vector(y, y_label)
    if xv.size != yv.size:
        raise ParameterError(
            describe(
                "samples are not paired",
                field=f"{x_label}/{y_label}",
                expected="two samples of the same length",
                found=f"{xv.size} values of {x_label!r} and {yv.size} of {y_label!r}",
            )
        )
    for arr, label in ((xv, x_label), (yv, y_label)):
        if np.any(np.isinf(arr)):
            bad = np.flatnonzero(np.isinf(arr)).tolist()
            raise DataQualityError(
                describe(
                    "sample holds infinite values",
                    field=label,
                    expected="finite numbers or NaN",
                    found=f"±inf at positions {bad}",
                )
            )
    return xv, yv


def _drop_nan_pairs(
    xv: FloatArray, yv: FloatArray, x_label: str, y_label: str, nan_policy: str
) -> tuple[FloatArray, FloatArray, int, list[Finding]]:
    """The pairs without NaN, how many were dropped and their finding (``nan_policy='raise'``: raise)."""
    nan_mask = np.isnan(xv) | np.isnan(yv)
    nan_dropped = int(nan_mask.sum())
    findings: list[Finding] = []
    if nan_dropped:
        bad = np.flatnonzero(nan_mask).tolist()
        if nan_policy == "raise":
            raise DataQualityError(
                describe(
                    "paired samples hold NaN",
                    field=f"{x_label}/{y_label}",
                    expected="no missing values (nan_policy='raise')",
                    found=f"NaN in {nan_dropped} pair(s) at positions {bad}",
                    fix="pass nan_policy='omit' to drop those pairs",
                )
            )
        msg = (
            f"{nan_dropped} of {xv.size} pairs dropped because {x_label} or {y_label} is NaN "
            f"(positions {bad})"
        )
        findings.append(
            Code.NAN_PAIRS_DROPPED.finding(
                msg,
                count=nan_dropped,
                source=f"wilcoxon {x_label} vs {y_label}",
            )
        )
    return xv[~nan_mask], yv[~nan_mask], nan_dropped, findings


def _check_enough(d: FloatArray, zeros: int, nan_dropped: int, x_label: str, y_label: str) -> None:
    n = int(d.size) - zeros
    if n < 2:
        raise DataQualityError(
            describe(
                "too few non-zero differences for a signed-rank test",
                field=f"{x_label} − {y_label}",
                expected="at least 2 pairs with x ≠ y",
                found=f"{n} non-zero of {d.size} complete pairs ({zeros} zero, {nan_dropped} with NaN)",
            )
        )


@dataclass(frozen=True)
class _RankSums:
    ranked: FloatArray  # the differences that enter the ranking
    n: int  # non-zero differences
    n_ranked: int
    t_plus: float
    t_minus: float
    mu: float
    sigma: float
    has_ties: bool


def _rank_sums(d: FloatArray, zero_method: str) -> _RankSums:
    """T⁺, T⁻ and the null moments with the tie (and zero) corrections of ``docs/stats.md`` §1."""
    from scipy import stats

    is_zero = d == 0
    zeros = int(is_zero.sum())
    ranked = d[~is_zero] if zero_method == "wilcox" else d
    absd = np.abs(ranked)
    ranks = stats.rankdata(absd)
    t_plus = float(ranks[ranked > 0].sum())
    t_minus = float(ranks[ranked < 0].sum())
    if zero_method == "zsplit":
        half = float(ranks[ranked == 0].sum()) / 2.0
        t_plus += half
        t_minus += half
    big_n = float(ranked.size)
    mu = big_n * (big_n + 1.0) / 4.0
    var = big_n * (big_n + 1.0) * (2.0 * big_n + 1.0) / 24.0
    if zero_method == "pratt":
        n0 = float(zeros)
        mu -= n0 * (n0 + 1.0) / 4.0
        var -= n0 * (n0 + 1.0) * (2.0 * n0 + 1.0) / 24.0
        tie_t = _tie_sizes(absd[absd != 0])
    else:
        tie_t = _tie_sizes(absd)
    var -= float(np.sum(tie_t**3 - tie_t)) / 48.0
    has_ties = bool(np.any(tie_t > 1)) or (zero_method != "wilcox" and zeros > 0)
    return _RankSums(
        ranked, int(d.size) - zeros, int(ranked.size), t_plus, t_minus, mu, math.sqrt(var), has_ties
    )


def _normal_p(rs: _RankSums, correction: bool, alternative: str) -> tuple[float, float]:
    """z (signed, with the continuity correction when asked) and its normal-approximation p."""
    from scipy import stats

    z = (rs.t_plus - rs.mu) / rs.sigma
    if correction:
        s = {"greater": 1.0, "less": -1.0}.get(alternative, float(np.sign(z)))
        z -= s * 0.5 / rs.sigma
    if alternative == "two-sided":
        return float(z), float(min(1.0, 2.0 * stats.norm.sf(abs(z))))
    if alternative == "greater":
        return float(z), float(stats.norm.sf(z))
    return float(z), float(stats.norm.cdf(z))


def _exact_p(
    rs: _RankSums, zero_method: str, alternative: str, n_resamples: int, seed: int
) -> tuple[float, str]:
    """The exact or permutation p (SciPy) and the name of the method."""
    from scipy import stats

    method: Any
    if not rs.has_ties and rs.n_ranked <= _EXACT_MAX_N:
        method, name = "exact", "exact"
    elif 2.0**rs.n_ranked <= n_resamples:
        method, name = stats.PermutationMethod(n_resamples=int(n_resamples)), "permutation_exact"
    else:
        method = stats.PermutationMethod(n_resamples=int(n_resamples), rng=np.random.default_rng(seed))
        name = "permutation_mc"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = stats.wilcoxon(rs.ranked, zero_method=zero_method, alternative=alternative, method=method)
    return float(res.pvalue), name


def _effect_sizes(xv: FloatArray, yv: FloatArray) -> tuple[float, float]:
    """RBC and the unpaired CLES in the x-over-y direction, as ``pingouin.wilcoxon`` defines them
    (computed here: pingouin's import pulls in seaborn and matplotlib; tested against it).

    RBC (Kerby 2014): with the non-zero differences d = x − y ranked by |d| (mid-ranks), (R₊ − R₋)/ΣR.
    CLES (Vargha & Delaney 2000): the share of all (xᵢ, yⱼ) pairs with xᵢ > yⱼ, ties counting ½."""
    from scipy.stats import rankdata

    diff = xv[:, None] - yv
    cles = float(np.where(diff == 0, 0.5, diff > 0).mean())
    d = xv - yv
    d = d[d != 0]
    r = rankdata(np.abs(d))
    rsum = r.sum()
    rbc = float(np.sum((d > 0) * r) / rsum - np.sum((d < 0) * r) / rsum)
    return rbc, cles
