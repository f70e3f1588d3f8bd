"""msdata.stats.wilcoxon and format_result against the paper's seven results, closed forms and SciPy.

Independent references: ``scipy.stats.wilcoxon(x, y, zero_method=..., correction=..., method="asymptotic")``
(its ``zstatistic`` is −|z| for two-sided tests), ``pingouin.wilcoxon`` for RBC and the unpaired CLES,
closed-form σ, counts of the signs of the differences for the paired share, and brute-force enumeration
of the 2ⁿ sign flips for exact p-values.
"""

from __future__ import annotations

import itertools
import math
import subprocess
import sys
import warnings

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from msdata.errors import DataQualityError, ParameterError
from msdata.stats import WILCOXON_COLUMNS, format_result, wilcoxon


def _pairs_with_negative_ranks(
    n: int, negative_ranks: set[int], scale: float = 0.1
) -> tuple[np.ndarray, np.ndarray]:
    """x, y whose differences have |d| ranks 1..n (no ties) and negative sign at ``negative_ranks``."""
    ranks = np.arange(1, n + 1)
    d = np.where(np.isin(ranks, list(negative_ranks)), -1.0, 1.0) * ranks * scale
    rng = np.random.default_rng(n + sum(negative_ranks))
    perm = rng.permutation(n)  # order of the pairs must not matter
    y = 10.0 + rng.uniform(0, 5, n)
    return y[perm] + d[perm], y[perm]


def _scipy_asymptotic(x: np.ndarray, y: np.ndarray, **kw: object) -> stats._morestats.WilcoxonResult:
    # reference call: scipy.stats.wilcoxon(x, y, zero_method="wilcox", correction=False, method="asymptotic")
    kw = {"zero_method": "wilcox", "correction": False, **kw}
    return stats.wilcoxon(x, y, method="asymptotic", **kw)


def _brute_force_p(d: np.ndarray, alternative: str = "two-sided") -> float:
    """Exact p of T⁺ by enumerating every sign flip of the non-zero |d| (average ranks)."""
    d = d[d != 0]
    ranks = stats.rankdata(np.abs(d))
    t_obs = ranks[d > 0].sum()
    sums = np.array(
        [
            sum(r for r, s in zip(ranks, signs, strict=True) if s)
            for signs in itertools.product((0, 1), repeat=d.size)
        ]
    )
    eps = 1e-9
    p_le = np.mean(sums <= t_obs + eps)
    p_ge = np.mean(sums >= t_obs - eps)
    if alternative == "greater":
        return float(p_ge)
    if alternative == "less":
        return float(p_le)
    return float(min(1.0, 2 * min(p_le, p_ge)))


# ---------------------------------------------------------------------------------------- the paper
# (n, negative ranks, |z| printed in analysis.md/the issue, where the paper uses it)
PAPER = [
    (6, set(), 2.2014, "correlation by role; MSI wada2018 vs driver gains (T = 0)"),
    (6, {1}, 1.9917, "MSI by role, mild (T = 1)"),
    (6, {4}, 1.3628, "MSI by role, hard (T = 4)"),
    (6, {2, 6}, 0.5241, "head roll by role, mild (T = 8)"),
    (6, {3, 6}, 0.3145, "head roll by role, hard (T = 9)"),
    (12, {1, 2, 3, 4, 9, 12}, 0.6276, "head roll mild vs hard (T = 31)"),
]


@pytest.mark.parametrize(("n", "neg", "z_abs", "what"), PAPER, ids=[p[3] for p in PAPER])
def test_paper_results_reproduced_and_match_scipy(n: int, neg: set[int], z_abs: float, what: str) -> None:
    x, y = _pairs_with_negative_ranks(n, neg)
    res = wilcoxon(x, y)
    row = res.iloc[0]
    t = sum(neg)
    assert row["n"] == n and row["zeros"] == 0 and row["n_pairs"] == n and row["nan_dropped"] == 0
    assert row["T_minus"] == t and row["T_plus"] == n * (n + 1) / 2 - t
    # closed form: mu = n(n+1)/4, sigma = sqrt(n(n+1)(2n+1)/24), no ties
    mu, sigma = n * (n + 1) / 4, math.sqrt(n * (n + 1) * (2 * n + 1) / 24)
    assert row["mu_T"] == pytest.approx(mu) and row["sigma_T"] == pytest.approx(sigma)
    assert row["z"] == pytest.approx((n * (n + 1) / 2 - t - mu) / sigma, abs=1e-12)
    assert round(abs(row["z"]), 4) == z_abs
    assert row["z"] > 0  # negatives are the minority: x tends to exceed y
    ref = _scipy_asymptotic(x, y)
    assert row["z"] == pytest.approx(-ref.zstatistic, abs=1e-12)
    assert row["p"] == pytest.approx(ref.pvalue, rel=1e-12)
    assert row["p"] == pytest.approx(2 * stats.norm.sf(z_abs), abs=1e-4)
    assert row["r"] == pytest.approx(abs(row["z"]) / math.sqrt(n))
    # no ties, no zeros: SciPy's exact distribution, checked by enumeration (n = 12: 4096 flips)
    assert row["p_exact_method"] == "exact"
    assert row["p_exact"] == pytest.approx(_brute_force_p(x - y), abs=1e-12)
    assert row["p_exact"] == pytest.approx(stats.wilcoxon(x, y, method="exact").pvalue)


def test_columns_and_types() -> None:
    x, y = _pairs_with_negative_ranks(6, {2})
    res = wilcoxon(x, y, x_label="driver", y_label="passenger")
    assert tuple(res.columns) == WILCOXON_COLUMNS and len(res) == 1
    row = res.iloc[0]
    assert (row["x_label"], row["y_label"], row["alternative"]) == ("driver", "passenger", "two-sided")
    assert row["mean_x"] == pytest.approx(np.mean(x)) and row["mean_y"] == pytest.approx(np.mean(y))
    assert row["median_diff"] == pytest.approx(np.median(x - y))
    assert row["findings"] == ""


def test_all_one_sign_exact_p_and_sign_of_z() -> None:
    x, y = _pairs_with_negative_ranks(6, set())
    up, down = wilcoxon(x, y).iloc[0], wilcoxon(y, x).iloc[0]
    assert up["p_exact"] == pytest.approx(0.03125) and down["p_exact"] == pytest.approx(0.03125)  # 2/2^6
    assert up["p"] == pytest.approx(0.0277, abs=5e-5)
    assert up["r"] == pytest.approx(0.8987, abs=5e-5)
    assert up["z"] == pytest.approx(-down["z"]) and up["z"] > 0
    assert (down["T_plus"], down["T_minus"]) == (up["T_minus"], up["T_plus"])
    assert not up["disagree"]


def test_disagreement_flag_for_the_papers_msi_mild_result() -> None:
    # T = 1, n = 6: normal p = 0.046 < 0.05 but exact p = 2 * 2/64 = 0.0625 > 0.05
    x, y = _pairs_with_negative_ranks(6, {1})
    row = wilcoxon(x, y).iloc[0]
    assert row["p"] < 0.05 < row["p_exact"]
    assert row["p_exact"] == pytest.approx(4 / 64)
    assert bool(row["disagree"])
    assert "exact_and_normal_disagree" in row["findings"]
    assert not wilcoxon(x, y, alpha=0.01).iloc[0]["disagree"]  # both above 0.01


# ---------------------------------------------------------------------------------------- ties and zeros
TIES_D = np.array([0.0, 0.0, 1.0, 1.0, -2.0, 3.0, 3.0, 3.0, -4.0, 5.0])


def test_ties_and_zeros_hand_computation_and_scipy() -> None:
    y = np.linspace(20.0, 29.0, TIES_D.size)
    x = y + TIES_D
    row = wilcoxon(x, y).iloc[0]
    # zeros dropped: |d| = 1 1 2 3 3 3 4 5 -> ranks 1.5 1.5 3 5 5 5 7 8; T- = 3 + 7 = 10, T+ = 26
    assert (row["n"], row["zeros"], row["n_pairs"]) == (8, 2, 10)
    assert (row["T_plus"], row["T_minus"]) == (26.0, 10.0)
    # sigma^2 = 8*9*17/24 - [(2^3-2) + (3^3-3)]/48 = 51 - 30/48
    sigma = math.sqrt(8 * 9 * 17 / 24 - (6 + 24) / 48)
    assert row["sigma_T"] == pytest.approx(sigma)
    assert row["z"] == pytest.approx((26 - 18) / sigma)
    ref = _scipy_asymptotic(x, y)
    assert row["z"] == pytest.approx(-ref.zstatistic) and row["p"] == pytest.approx(ref.pvalue)
    # ties -> permutation test over all 2^8 sign flips of the non-zero differences
    assert row["p_exact_method"] == "permutation_exact"
    assert row["p_exact"] == pytest.approx(_brute_force_p(TIES_D))
    assert "zero_differences" in row["findings"]


@pytest.mark.parametrize("zero_method", ["pratt", "zsplit"])
@pytest.mark.parametrize("alternative", ["two-sided", "greater", "less"])
def test_zero_methods_match_scipy(zero_method: str, alternative: str) -> None:
    y = np.linspace(1.0, 2.0, TIES_D.size)
    x = y + TIES_D
    row = wilcoxon(x, y, zero_method=zero_method, alternative=alternative).iloc[0]  # type: ignore[arg-type]
    ref = _scipy_asymptotic(x, y, zero_method=zero_method, alternative=alternative)
    z_ref = -ref.zstatistic if alternative == "two-sided" else ref.zstatistic
    assert row["z"] == pytest.approx(z_ref) and row["p"] == pytest.approx(ref.pvalue)
    assert row["n_ranked"] == TIES_D.size and row["n"] == 8
    assert row["r"] == pytest.approx(abs(row["z"]) / math.sqrt(TIES_D.size))
    exact_ref = stats.wilcoxon(
        x - y, zero_method=zero_method, alternative=alternative, method=stats.PermutationMethod()
    )
    assert row["p_exact"] == pytest.approx(exact_ref.pvalue)


def test_pratt_moments_by_hand() -> None:
    y = np.zeros(TIES_D.size)
    row = wilcoxon(TIES_D, y, zero_method="pratt").iloc[0]
    # all 10 ranked: |d| 0 0 1 1 2 3 3 3 4 5 -> ranks 1.5 1.5 3.5 3.5 5 7 7 7 9 10; zeros' ranks dropped
    assert (row["T_plus"], row["T_minus"]) == (3.5 + 3.5 + 21 + 10, 5 + 9)
    mu = (10 * 11 - 2 * 3) / 4  # Cureton: N(N+1)/4 - n0(n0+1)/4
    var = (10 * 11 * 21 - 2 * 3 * 5) / 24 - (6 + 24) / 48  # zeros' tie group excluded
    assert row["mu_T"] == pytest.approx(mu) and row["sigma_T"] == pytest.approx(math.sqrt(var))


@pytest.mark.parametrize("alternative", ["greater", "less"])
def test_one_sided_against_scipy(alternative: str) -> None:
    x, y = _pairs_with_negative_ranks(6, {1})
    row = wilcoxon(x, y, alternative=alternative).iloc[0]  # type: ignore[arg-type]
    ref = _scipy_asymptotic(x, y, alternative=alternative)
    assert row["z"] == pytest.approx(ref.zstatistic) and row["p"] == pytest.approx(ref.pvalue)
    expected = stats.norm.sf(row["z"]) if alternative == "greater" else stats.norm.cdf(row["z"])
    assert row["p"] == pytest.approx(expected)
    assert row["p_exact"] == pytest.approx(_brute_force_p(x - y, alternative))
    assert format_result(row).split(", ")[4] == "one-tailed"


@pytest.mark.parametrize("alternative", ["two-sided", "greater", "less"])
def test_continuity_correction_against_scipy(alternative: str) -> None:
    y = np.linspace(1.0, 2.0, TIES_D.size)
    x = y + TIES_D
    row = wilcoxon(x, y, correction=True, alternative=alternative).iloc[0]  # type: ignore[arg-type]
    ref = _scipy_asymptotic(x, y, correction=True, alternative=alternative)
    z_ref = -ref.zstatistic if alternative == "two-sided" else ref.zstatistic
    assert row["z"] == pytest.approx(z_ref) and row["p"] == pytest.approx(ref.pvalue)
    # by hand for two-sided: z = (T+ - mu - 0.5) / sigma with T+ > mu
    if alternative == "two-sided":
        assert row["z"] == pytest.approx((26 - 18 - 0.5) / row["sigma_T"])


def test_large_sample_with_ties_uses_seeded_monte_carlo() -> None:
    rng = np.random.default_rng(3)
    d = np.round(rng.normal(0.3, 1.0, 40), 1)
    a = wilcoxon(d, np.zeros_like(d), n_resamples=2000).iloc[0]
    b = wilcoxon(d, np.zeros_like(d), n_resamples=2000).iloc[0]
    assert a["p_exact_method"] == "permutation_mc"
    assert a["p_exact"] == b["p_exact"]  # seeded
    assert a["p_exact"] == pytest.approx(a["p"], abs=0.03)  # n = 40: the normal approximation is good


# ---------------------------------------------------------------------------------------- effect sizes
@pytest.mark.parametrize("neg", [set(), {1}, {2, 6}, {1, 2, 3, 4, 5}])
def test_rbc_and_unpaired_cles_against_pingouin_and_closed_form(neg: set[int]) -> None:
    import pingouin

    x, y = _pairs_with_negative_ranks(6, neg)
    row = wilcoxon(x, y).iloc[0]
    pg = pingouin.wilcoxon(x, y, alternative="two-sided")
    assert row["rbc"] == pytest.approx(pg["RBC"].iloc[0])
    assert row["cles_unpaired"] == pytest.approx(pg["CLES"].iloc[0])
    assert row["rbc"] == pytest.approx((row["T_plus"] - row["T_minus"]) / (row["T_plus"] + row["T_minus"]))
    # CLES = P(X > Y) + P(X = Y)/2 over all x-y combinations, paired or not (Vargha & Delaney)
    diff = x[:, None] - y[None, :]
    assert row["cles_unpaired"] == pytest.approx(((diff > 0).sum() + 0.5 * (diff == 0).sum()) / diff.size)
    # the paired share: the pairs with x > y (no zeros here)
    assert (row["n_positive"], row["n_negative"]) == (6 - len(neg), len(neg))
    assert row["share_positive"] == pytest.approx((6 - len(neg)) / 6)
    # direction kept x over y for one-sided tests too (pingouin flips them for "less")
    less = wilcoxon(x, y, alternative="less").iloc[0]
    assert (less["rbc"], less["cles_unpaired"], less["share_positive"]) == (
        row["rbc"],
        row["cles_unpaired"],
        row["share_positive"],
    )


def test_rbc_ignores_zero_differences() -> None:
    row = wilcoxon(TIES_D, np.zeros(TIES_D.size)).iloc[0]
    assert row["rbc"] == pytest.approx((26 - 10) / 36)


# ---------------------------------------------------------------------------------------- NaN
def test_nan_pairs_dropped_and_counted() -> None:
    x, y = _pairs_with_negative_ranks(6, {2})
    xn, yn = np.append(x, [np.nan, 1.0]), np.append(y, [2.0, np.nan])
    row = wilcoxon(xn, yn).iloc[0]
    clean = wilcoxon(x, y).iloc[0]
    assert row["nan_dropped"] == 2 and row["n_pairs"] == 6
    assert row["z"] == clean["z"] and row["p_exact"] == clean["p_exact"]
    assert "nan_pairs_dropped" in row["findings"] and "positions [6, 7]" in row["findings"]
    with pytest.raises(DataQualityError, match=r"positions \[6, 7\]"):
        wilcoxon(xn, yn, nan_policy="raise")


def test_object_input_with_none_is_nan() -> None:
    x, y = _pairs_with_negative_ranks(6, {2})
    row = wilcoxon([*x.tolist(), None], [*y.tolist(), 1.0]).iloc[0]
    assert row["nan_dropped"] == 1 and row["n"] == 6


# ---------------------------------------------------------------------------------------- bad input
BAD = [
    ("unpaired", [1.0, 2.0, 3.0], [1.0, 2.0], ParameterError, "same length"),
    ("text", [1.0, "a", 3.0], [1.0, 2.0, 3.0], ParameterError, "not numeric.*'a'"),
    ("2-D", [[1.0, 2.0], [3.0, 4.0]], [[1.0, 2.0], [3.0, 4.0]], ParameterError, "one-dimensional"),
    ("boolean", [True, False, True], [1.0, 2.0, 3.0], ParameterError, "boolean"),
    ("all NaN", [np.nan, np.nan, np.nan], [1.0, 2.0, 3.0], DataQualityError, "too few non-zero"),
    ("all zero", [1.0, 2.0, 3.0], [1.0, 2.0, 3.0], DataQualityError, r"0 non-zero of 3.*3 zero"),
    ("one non-zero", [1.0, 2.0, 3.5], [1.0, 2.0, 3.0], DataQualityError, "1 non-zero"),
    ("empty", [], [], DataQualityError, "too few non-zero"),
    ("infinite", [1.0, np.inf, 3.0], [1.0, 2.0, 3.0], DataQualityError, "infinite.*positions \\[1\\]"),
]


@pytest.mark.parametrize(("case", "x", "y", "exc", "match"), BAD, ids=[b[0] for b in BAD])
def test_bad_input(case: str, x: list[object], y: list[object], exc: type[Exception], match: str) -> None:
    with pytest.raises(exc, match=match):
        wilcoxon(x, y, x_label="driver", y_label="passenger")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("option", "value", "match"),
    [
        ("alternative", "two-tailed", "alternative"),
        ("zero_method", "drop", "zero_method"),
        ("nan_policy", "propagate", "nan_policy"),
        ("alpha", 1.5, "alpha"),
        ("correction", "yes", "correction"),
        ("n_resamples", 0, "n_resamples"),
    ],
    ids=str,
)
def test_bad_options(option: str, value: object, match: str) -> None:
    x, y = _pairs_with_negative_ranks(6, {2})
    with pytest.raises(ParameterError, match=match):
        wilcoxon(x, y, **{option: value})  # type: ignore[arg-type]


def test_series_pairing_rules() -> None:
    x, y = _pairs_with_negative_ranks(6, {2})
    sx, sy = pd.Series(x, index=list("abcdef")), pd.Series(y, index=list("abcdef"))
    assert wilcoxon(sx, sy).iloc[0]["z"] == pytest.approx(wilcoxon(x, y).iloc[0]["z"])
    with pytest.raises(ParameterError, match="different indexes"):
        wilcoxon(sx, pd.Series(y, index=list("fedcba")))
    with pytest.raises(ParameterError, match="table, not a vector"):
        wilcoxon(pd.DataFrame({"a": x}), y)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------- text
# (negative ranks, sign of x - y, z decimals the paper prints, the paper's words in §4.2)
PAPER_TEXT = [
    ({2, 6}, 1, 3, "z = 0.524, n = 6, ties = 0, p = 0.600, two-tailed"),
    ({3, 6}, 1, 3, "z = 0.314, n = 6, ties = 0, p = 0.753, two-tailed"),
    (set(), 1, 2, "z = 2.20, n = 6, ties = 0, p = 0.028, two-tailed, r = 0.898"),
    ({1}, 1, 2, "z = 1.99, n = 6, ties = 0, p = 0.046, two-tailed, r = 0.812"),
    ({4}, 1, 2, "z = 1.36, n = 6, ties = 0, p = 0.173, two-tailed"),
    (set(), -1, 3, "z = -2.201, n = 6, ties = 0, p = 0.028, two-tailed, r = 0.899"),
]


@pytest.mark.parametrize(("neg", "sign", "zdec", "paper"), PAPER_TEXT, ids=[p[3] for p in PAPER_TEXT])
def test_text_matches_the_paper(neg: set[int], sign: int, zdec: int, paper: str) -> None:
    """The paper (SPSS) prints |z| (its −2.201 is the one comparison printed with a sign); msdata prints
    the signed z of the table (z > 0 when x tends to exceed y) with the direction in words after it."""
    x, y = _pairs_with_negative_ranks(6, neg)
    row = wilcoxon(x, y) if sign > 0 else wilcoxon(y, x)
    text = format_result(row, z_decimals=zdec)
    z_part, rest = paper.replace("z = -", "z = ").split(",", 1)
    signed = z_part if sign > 0 else z_part.replace("z = ", "z = -")  # msdata prints the signed z
    direction = "(x > y)" if sign > 0 else "(x < y)"
    assert text.startswith(f"{signed} {direction},{rest}")  # the paper omits r for non-significant results


def test_text_n12_and_full_style() -> None:
    x, y = _pairs_with_negative_ranks(12, {1, 2, 3, 4, 9, 12})
    row = wilcoxon(x, y).iloc[0]
    assert format_result(row, z_decimals=3).startswith(
        "z = 0.628 (x > y), n = 12, ties = 0, p = 0.530, two-tailed"
    )
    full = format_result(row, style="full")
    assert full.startswith("z = 0.6276, n = 12, ties = 0, T+ = 47, T- = 31, p = 0.5303, exact p = ")
    assert "r = 0.1812" in full and "RBC = " in full


def test_text_paper_r_uses_rounded_z() -> None:
    # z = 1.9917 -> printed 1.99 -> r = 1.99/sqrt(6) = 0.812 (unrounded z would give 0.813)
    x, y = _pairs_with_negative_ranks(6, {1})
    row = wilcoxon(x, y).iloc[0]
    assert f"{row['r']:.3f}" == "0.813"
    assert format_result(row).endswith("r = 0.812")


def test_text_small_p_and_bad_rows() -> None:
    x, y = _pairs_with_negative_ranks(30, set())
    assert "p < 0.001" in format_result(wilcoxon(x, y))
    with pytest.raises(ParameterError, match="missing"):
        format_result({"z": 1.0})
    two = pd.concat([wilcoxon(x, y), wilcoxon(y, x)])
    with pytest.raises(ParameterError, match="2 rows"):
        format_result(two)
    with pytest.raises(ParameterError, match="style"):
        format_result(wilcoxon(x, y), style="apa")  # type: ignore[arg-type]


# --------------------------------------------------------------------- pingouin as the reference only
def test_effect_sizes_and_holm_equal_pingouin_bit_for_bit() -> None:
    import pingouin

    from msdata.stats import adjust_holm

    rng = np.random.default_rng(4)
    for n in (5, 12, 31):
        x = np.round(rng.normal(0.0, 1.0, n), 1)  # rounded: ties and zero differences occur
        y = np.round(x + rng.normal(0.2, 0.5, n), 1)
        row = wilcoxon(x, y).iloc[0]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            pg = pingouin.wilcoxon(x, y, alternative="two-sided", correction=False)
        assert row["rbc"] == pg["RBC"].iloc[0] and row["cles_unpaired"] == pg["CLES"].iloc[0]
    p = np.array([0.5, 0.003, np.nan, 0.32, 0.054, 0.0003, 0.054, 0.9])
    _, ref = pingouin.multicomp(p, method="holm")
    np.testing.assert_array_equal(adjust_holm(p), ref)


def test_the_statistics_do_not_import_pingouin() -> None:
    code = (
        "import sys, numpy as np\n"
        "from msdata.stats import wilcoxon, adjust_holm\n"
        "wilcoxon(np.arange(8.0), np.arange(8.0)[::-1]); adjust_holm([0.1, 0.2])\n"
        "print('pingouin' in sys.modules, 'matplotlib' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
