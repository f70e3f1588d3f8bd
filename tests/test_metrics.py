"""The maths of the per-run metrics (msdata.metrics) against hand-computable cases and SciPy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import pearsonr

from msdata.metrics import (
    XcorrLobe,
    ambiguous_lobes,
    fill_nan,
    head_roll_metrics,
    is_constant,
    lagged_xcorr,
    msdv_of,
    pearson,
    quarter_period_lag_s,
    rms,
    xcorr_lobes,
)

FS = 100.0


# ---------------------------------------------------------------------- elementary metrics
@settings(max_examples=30, deadline=None)
@given(amp=st.floats(0.1, 10.0), f=st.floats(0.1, 2.0), periods=st.integers(1, 10))
def test_rms_of_a_sinusoid_is_a_over_sqrt2(amp: float, f: float, periods: int) -> None:
    t = np.arange(0, periods / f, 1 / 1000.0)
    assert rms(amp * np.sin(2 * np.pi * f * t)) == pytest.approx(amp / math.sqrt(2), rel=2e-3)
    # about zero vs about the mean
    assert rms(amp * np.sin(2 * np.pi * f * t) + 3.0, remove_mean=True) == pytest.approx(
        amp / math.sqrt(2), rel=2e-3
    )
    assert rms(np.full(10, 3.0)) == pytest.approx(3.0)


def test_pearson_anticorrelated_and_against_scipy() -> None:
    x = np.sin(np.linspace(0, 10, 500))
    assert pearson(x, -0.5 * x + 2.0) == pytest.approx(-1.0)
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=200), rng.normal(size=200)
    b = b + 0.5 * a
    assert pearson(a, b) == pytest.approx(pearsonr(a, b).statistic, abs=1e-12)
    a[5] = np.nan
    ok = np.isfinite(a)
    assert pearson(a, b) == pytest.approx(pearsonr(a[ok], b[ok]).statistic, abs=1e-12)


@pytest.mark.parametrize("lag_s", [0.25, -0.4, 0.0], ids=["head-after", "head-before", "in-phase"])
def test_lagged_xcorr_finds_a_known_lag(lag_s: float) -> None:
    t = np.arange(0, 30, 1 / FS)
    x = np.sin(2 * np.pi * 0.3 * t) + 0.3 * np.sin(2 * np.pi * 0.71 * t)
    y = -2.0 * (np.sin(2 * np.pi * 0.3 * (t - lag_s)) + 0.3 * np.sin(2 * np.pi * 0.71 * (t - lag_s)))
    lag, peak = lagged_xcorr(x, y, FS, max_lag_s=1.0)
    assert lag == pytest.approx(lag_s, abs=0.5 / FS)
    assert peak == pytest.approx(-1.0, abs=1e-3)  # anti-correlated: the sign is kept


# ---------------------------------------------------------------------- the lobes of a periodic r(L)
SLALOM_HZ = 0.37  # the hard slalom: ±1 s spans 1.5 half periods
HEAD_LAG_S = 0.5


def _slalom_with_harmonic(c: float, c_head: float) -> tuple[np.ndarray, np.ndarray]:
    """a_y = sin ωt + c sin 2ωt (left and right curves unlike), over 20 whole periods; the head follows
    the fundamental 0.5 s late and carries the second harmonic inverted, c_head: φ = sin ω(t − L₀) −
    c_head sin 2ω(t − L₀).

    Over whole periods r(L) = [cos ω(L − L₀) − c·c_head cos 2ω(L − L₀)] / √((1 + c²)(1 + c_head²)):
    at L₀ (1 − c·c_head)/N, at L₀ − T/2 (half a period earlier, the fundamental inverted)
    −(1 + c·c_head)/N, the larger |r|, and both inside ±1 s at 0.37 Hz."""
    t = np.arange(0, 20 / SLALOM_HZ, 1 / FS)
    w = 2 * np.pi * SLALOM_HZ
    a_y = np.sin(w * t) + c * np.sin(2 * w * t)
    head = np.sin(w * (t - HEAD_LAG_S)) - c_head * np.sin(2 * w * (t - HEAD_LAG_S))
    return a_y, head


def _r_at(x: np.ndarray, y: np.ndarray, lag_s: float) -> float:
    """r(x(t), y(t + L)) at the nearest integer lag, by np.corrcoef on the overlapping pairs."""
    k = round(lag_s * FS)
    a, b = (x[: x.size - k], y[k:]) if k >= 0 else (x[-k:], y[: y.size + k])
    return float(np.corrcoef(a, b)[0, 1])


def test_quarter_period_lag_range() -> None:
    assert quarter_period_lag_s(SLALOM_HZ) == pytest.approx(1 / (4 * SLALOM_HZ), rel=1e-15)  # 0.676 s
    assert quarter_period_lag_s(0.2) == 1.0  # T/4 = 1.25 s: capped at the fixed 1 s
    assert quarter_period_lag_s(0.2, max_lag_s=2.0) == pytest.approx(1.25)
    for undefined in (float("nan"), 0.0, -0.3, float("inf")):
        assert quarter_period_lag_s(undefined) == 1.0  # no dominant frequency: the fixed range


def test_the_quarter_period_range_takes_the_lobe_the_fixed_range_misses() -> None:
    c, c_head = 0.3, 0.15
    a_y, head = _slalom_with_harmonic(c, c_head)
    n = math.sqrt((1 + c**2) * (1 + c_head**2))
    half = 0.5 / SLALOM_HZ
    right, wrong = (1 - c * c_head) / n, -(1 + c * c_head) / n  # closed form: 0.905 and −0.990
    assert _r_at(a_y, head, HEAD_LAG_S) == pytest.approx(right, abs=2e-3)
    assert _r_at(a_y, head, HEAD_LAG_S - half) == pytest.approx(wrong, abs=2e-3)
    # the old rule, ±1 s: the other lobe, half a period earlier with the sign flipped
    lag, peak = lagged_xcorr(a_y, head, FS, max_lag_s=1.0)
    assert lag == pytest.approx(HEAD_LAG_S - half, abs=1 / FS)
    assert peak == pytest.approx(_r_at(a_y, head, lag), abs=1e-9) and peak < 0
    # ± a quarter period holds one lobe: the head's lag and the sign of its response
    lag, peak = lagged_xcorr(a_y, head, FS, max_lag_s=quarter_period_lag_s(SLALOM_HZ), lobes_only=True)
    assert lag == pytest.approx(HEAD_LAG_S, abs=1 / FS)
    assert peak == pytest.approx(_r_at(a_y, head, lag), abs=1e-9)
    assert peak == pytest.approx(right, abs=2e-3)
    # the two lobes within ±1 s, not nearly equal (|r| differ by 2·c·c_head/N = 0.085 > 0.05)
    lobes = xcorr_lobes(a_y, head, FS, max_lag_s=1.0)
    assert [(round(b.lag_s, 1), math.copysign(1, b.r)) for b in lobes] == [(-0.9, -1.0), (0.5, 1.0)]
    assert ambiguous_lobes(lobes) is None


def test_nearly_equal_lobes_of_opposite_sign() -> None:
    c, c_head = 0.2, 0.1  # |r| differ by 2·c·c_head/N = 0.039 ≤ 0.05
    a_y, head = _slalom_with_harmonic(c, c_head)
    n = math.sqrt((1 + c**2) * (1 + c_head**2))
    pair = ambiguous_lobes(xcorr_lobes(a_y, head, FS, max_lag_s=1.0))
    assert pair is not None
    strong, weak = pair
    assert strong.lag_s == pytest.approx(HEAD_LAG_S - 0.5 / SLALOM_HZ, abs=1 / FS)
    assert strong.r == pytest.approx(-(1 + c * c_head) / n, abs=2e-3)
    assert weak.lag_s == pytest.approx(HEAD_LAG_S, abs=1 / FS)
    assert weak.r == pytest.approx((1 - c * c_head) / n, abs=2e-3)
    assert abs(strong.r) - abs(weak.r) == pytest.approx(2 * c * c_head / n, abs=2e-3)
    # the tolerance is inclusive and named
    assert ambiguous_lobes(list(pair), tolerance=0.03) is None
    assert ambiguous_lobes([XcorrLobe(0.57, -0.906), XcorrLobe(-0.74, 0.904)]) == (
        XcorrLobe(0.57, -0.906),
        XcorrLobe(-0.74, 0.904),
    )
    assert ambiguous_lobes([XcorrLobe(0.57, -0.906), XcorrLobe(-0.3, -0.9)]) is None  # one sign only


def test_the_quarter_period_rule_takes_the_lobe_not_the_edge() -> None:
    """c = 0.2, c_head = 0.3: the stronger lobe (r = −1.06/N = −0.995) lies at L₀ − T/2 = −0.85 s, 0.18 s
    beyond the quarter-period edge −0.67 s, where its flank still has |r| ≈ 0.90, more than the head's
    own lobe at L₀ (0.94/N = 0.883): the largest |r| in the range is that edge, the strongest lobe L₀."""
    c, c_head = 0.2, 0.3
    a_y, head = _slalom_with_harmonic(c, c_head)
    n = math.sqrt((1 + c**2) * (1 + c_head**2))
    quarter = quarter_period_lag_s(SLALOM_HZ)
    edge = math.floor(quarter * FS) / FS  # the last whole sample lag inside ±T/4
    assert abs(_r_at(a_y, head, -edge)) > abs(_r_at(a_y, head, HEAD_LAG_S))
    assert lagged_xcorr(a_y, head, FS, max_lag_s=quarter)[0] == pytest.approx(-edge, abs=1e-12)
    lag, peak = lagged_xcorr(a_y, head, FS, max_lag_s=quarter, lobes_only=True)
    assert lag == pytest.approx(HEAD_LAG_S, abs=1 / FS)
    assert peak == pytest.approx(_r_at(a_y, head, lag), abs=1e-9)
    assert peak == pytest.approx((1 - c * c_head) / n, abs=2e-3)
    # no lobe inside the range: the edge, as without lobes_only
    tight = lagged_xcorr(a_y, head, FS, max_lag_s=0.3, lobes_only=True)
    assert tight == lagged_xcorr(a_y, head, FS, max_lag_s=0.3) and tight[0] == pytest.approx(0.3)


def test_a_maximum_at_the_edge_of_the_range_is_not_a_lobe() -> None:
    """At 0.2 Hz, head lag 0.3 s, r(L) = −cos ω(L − 0.3) crosses zero at −0.95 s: |r| rises again toward
    the edge −1 s (the next lobe is at −2.2 s), and that rise is no lobe."""
    t = np.arange(0, 60, 1 / FS)
    a_y = np.sin(2 * np.pi * 0.2 * t)
    head = -np.sin(2 * np.pi * 0.2 * (t - 0.3))
    assert abs(_r_at(a_y, head, -1.0)) > abs(_r_at(a_y, head, -0.98)) > 0
    lobes = xcorr_lobes(a_y, head, FS, max_lag_s=1.0)
    assert len(lobes) == 1 and lobes[0].lag_s == pytest.approx(0.3, abs=0.5 / FS)
    assert lobes[0].r == pytest.approx(-1.0, abs=1e-9)
    assert xcorr_lobes(a_y, np.full(t.size, 0.1), FS) == []  # a constant head roll: none


def test_a_numerically_constant_series_has_no_correlation() -> None:
    """A head rigidly fixed to the car: its relative roll is constant up to rounding (1e-16 rad), which
    a plain Pearson formula turns into an arbitrary r (−0.67 was seen); it must be NaN."""
    rng = np.random.default_rng(3)
    t = np.arange(0, 20, 1 / FS)
    a_y = 2.0 * np.sin(2 * np.pi * 0.3 * t)
    rel = 0.02 + 1e-16 * rng.normal(size=t.size)  # constant relative roll, rounding noise
    assert is_constant(rel) and not is_constant(rel + 1e-8 * np.sin(t))
    assert math.isnan(pearson(a_y, rel))
    assert all(math.isnan(v) for v in lagged_xcorr(a_y, rel, FS))
    vals = head_roll_metrics(a_y, 0.01 * a_y, rel, FS)
    assert math.isnan(vals["corr_lat_acc_head_roll_rel"])
    assert vals["corr_lat_acc_head_roll"] == pytest.approx(1.0)
    assert vals["rms_head_roll_rel_demeaned_deg"] == pytest.approx(0.0, abs=1e-9)


def test_head_roll_metrics_absolute_demeaned_and_mean() -> None:
    """RMS about zero² = RMS about the mean² + mean² (the two head-roll references)."""
    t = np.arange(0, 30, 1 / FS)
    a_y = 2.5 * np.sin(2 * np.pi * 0.21 * t)
    roll = np.radians(1.2) * np.sin(2 * np.pi * 0.21 * t - 0.4) + np.radians(2.0)
    vals = head_roll_metrics(a_y, roll, roll, FS)
    assert vals["mean_head_roll_deg"] == pytest.approx(math.degrees(float(np.mean(roll))))
    assert vals["rms_head_roll_deg"] ** 2 == pytest.approx(
        vals["rms_head_roll_demeaned_deg"] ** 2 + vals["mean_head_roll_deg"] ** 2, rel=1e-12
    )
    assert vals["rms_head_roll_demeaned_deg"] == pytest.approx(math.degrees(np.std(roll)), rel=1e-12)
    assert vals["corr_lat_acc_head_roll"] == pytest.approx(pearsonr(a_y, roll).statistic, abs=1e-12)


def test_absolute_and_relative_head_roll_are_measured_each_from_its_own_series() -> None:
    """Distinct absolute and relative rolls, sinusoids over whole periods (10 at 0.25 Hz): each column
    from its own series, against the closed forms. For x = A sin(ωt + θ) + m: mean m, RMS about the
    mean A/√2, about zero √(A²/2 + m²); r with a_y = sin(ωt) is cos θ; the absolute roll lags a_y by
    −θ/ω (θ < 0), where r peaks at the cosine of the sub-sample remainder (≈ 1)."""
    t = np.arange(0, 40, 1 / FS)
    w = 2 * np.pi * 0.25
    a_y = 2.5 * np.sin(w * t)
    A, th, m = np.radians(1.2), -0.4, np.radians(2.0)  # absolute: amplitude, phase, mean
    B, ph, n = np.radians(0.7), 2.1, np.radians(-0.5)  # relative to the vehicle
    roll = A * np.sin(w * t + th) + m
    rel = B * np.sin(w * t + ph) + n
    vals = head_roll_metrics(a_y, roll, rel, FS)
    deg = math.degrees
    expected = {
        "mean_head_roll_deg": deg(m),
        "rms_head_roll_deg": deg(math.sqrt(A**2 / 2 + m**2)),
        "rms_head_roll_demeaned_deg": deg(A / math.sqrt(2)),
        "corr_lat_acc_head_roll": math.cos(th),
        "mean_head_roll_rel_deg": deg(n),
        "rms_head_roll_rel_deg": deg(math.sqrt(B**2 / 2 + n**2)),
        "rms_head_roll_rel_demeaned_deg": deg(B / math.sqrt(2)),
        "corr_lat_acc_head_roll_rel": math.cos(ph),
    }
    for col, value in expected.items():
        assert vals[col] == pytest.approx(value, rel=1e-12, abs=1e-12), col
    # the lag and peak are those of the absolute roll (lag −θ/ω = 0.255 s, 25.46 samples)
    assert vals["xcorr_lag_s"] == pytest.approx(-th / w, abs=0.5 / FS)
    assert vals["xcorr_peak"] == pytest.approx(math.cos(-th - 25 * w / FS), abs=1e-5)


def test_fill_nan_and_msdv_columns() -> None:
    sickness = pytest.importorskip("msdata.sickness")
    a = np.array([[1.0, np.nan], [np.nan, np.nan], [3.0, np.nan]])
    assert fill_nan(a)[:, 0].tolist() == [1.0, 2.0, 3.0] and np.isnan(fill_nan(a)[:, 1]).all()
    t = np.arange(0, 40, 1 / FS)
    x = np.column_stack([2.0 * np.sin(2 * np.pi * 0.2 * t), np.full(t.size, np.nan)])
    y, z = msdv_of(x, FS)
    assert y == pytest.approx(float(sickness.msdv(x[:, 0], FS)), rel=1e-12) and math.isnan(z)
