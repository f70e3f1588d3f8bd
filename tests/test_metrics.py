"""The maths of the per-run metrics (msdata.metrics) against hand-computable cases and SciPy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import pearsonr

from msdata.metrics import (
    fill_nan,
    head_roll_metrics,
    is_constant,
    lagged_xcorr,
    msdv_of,
    pearson,
    rms,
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
