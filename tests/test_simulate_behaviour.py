"""Individual head behaviour: the random head movements are stationary from the first sample (no filter
start or end transient), and the behaviour formulas hold."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter, sosfilt

from msdata.simulate import HeadBehaviour, simulate_behaviour_roll, smooth_noise
from msdata.simulate.head import noise_burn_in

# (rate Hz, cutoff Hz): the head behaviour noise (200 Hz truth grid, 0.3 / 0.5 Hz) and the vehicle
# IMU's orientation-filter errors (40 Hz, 0.02 / 0.05 Hz) of the sample session
CASES = [(200.0, 0.3), (200.0, 0.5), (40.0, 0.02), (40.0, 0.05)]
SEEDS = range(400)


def _edge_ratios(rate: float, cutoff: float, n: int, edge_s: float = 2.0) -> tuple[float, float, float]:
    """Mean square over seeds of the first and the last ``edge_s`` of a record, each ÷ that of the whole
    records, and the whole records' mean square (÷ the nominal 1)."""
    k = round(edge_s * rate)
    first, last, whole = [], [], []
    for seed in SEEDS:
        x = smooth_noise(n, rate, 1.0, cutoff, np.random.default_rng(seed))
        whole.append(np.mean(x**2))
        first.append(np.mean(x[:k] ** 2))
        last.append(np.mean(x[-k:] ** 2))
    w = float(np.mean(whole))
    return float(np.mean(first)) / w, float(np.mean(last)) / w, w


@pytest.mark.parametrize(("rate", "cutoff"), CASES)
def test_noise_edges_have_the_statistics_of_the_record(rate, cutoff):
    # records of 100 s (200 Hz) or 200 s (40 Hz): the first and last 2 s have the records' mean square
    # (before the burn-in the first 2 s had 12–44 times it: the filter started from the steady state of
    # one white-noise sample), which is the nominal RMS²
    n = round((100.0 if rate > 100 else 200.0) * rate)
    first, last, whole = _edge_ratios(rate, cutoff, n)
    assert first == pytest.approx(1.0, abs=0.2)
    assert last == pytest.approx(1.0, abs=0.2)
    assert whole == pytest.approx(1.0, abs=0.1)


def test_noise_ensemble_variance_is_flat_in_time():
    """Across seeds, the variance at the first and last samples equals the variance mid-record."""
    n, rate = 4000, 200.0
    x = np.array([smooth_noise(n, rate, 1.0, 0.3, np.random.default_rng(s)) for s in range(800)])
    var = np.mean(x**2, axis=0)
    mid = float(np.mean(var[n // 4 : 3 * n // 4]))
    assert mid == pytest.approx(1.0, abs=0.1)
    for i in (0, 1, 10, 100, n - 1):
        assert var[i] == pytest.approx(mid, rel=0.2), i


class _Impulse:
    """Stands in for the random generator: its "white noise" is one unit impulse in the middle."""

    def standard_normal(self, m: int) -> np.ndarray:
        x = np.zeros(m)
        x[m // 2] = 1.0
        return x


@pytest.mark.parametrize(("rate", "cutoff"), CASES)
def test_noise_standard_deviation_is_exactly_rms(rate, cutoff):
    """The process is unit white noise through a linear filter scaled by rms / gain, so its variance is
    rms² · Σ g_k² with g the filter's impulse response: fed one unit impulse, the output's Σ y² must be
    rms² (to rounding; the record holds the response until it has decayed below 1e-12)."""
    burn = noise_burn_in(butter(2, cutoff / (rate / 2), output="sos"))
    y = smooth_noise(4 * burn, rate, 1.7, cutoff, _Impulse())  # type: ignore[arg-type]
    assert float(np.sum(y**2)) == pytest.approx(1.7**2, rel=1e-9)


def test_noise_is_seeded_and_scaled():
    a = smooth_noise(5000, 200.0, 1.7, 0.3, np.random.default_rng(3))
    b = smooth_noise(5000, 200.0, 1.7, 0.3, np.random.default_rng(3))
    assert np.array_equal(a, b)
    # proportional to rms, exactly (was: a 25-s record's own RMS within 50 % of 1.7; that RMS scatters
    # by 18 % about the process's, from its autocorrelation, so it cannot pin the scale: the impulse
    # test above does)
    unit = smooth_noise(5000, 200.0, 1.0, 0.3, np.random.default_rng(3))
    np.testing.assert_allclose(a, 1.7 * unit, rtol=1e-12, atol=0.0)
    long = smooth_noise(400_000, 200.0, 1.7, 0.3, np.random.default_rng(4))
    # a 2000-s record's RMS scatters by 2.0 % (1 σ) about the process's standard deviation
    assert np.sqrt(np.mean(long**2)) == pytest.approx(1.7, rel=0.03)
    assert smooth_noise(10, 200.0, 1.0, 0.3, np.random.default_rng(0)).shape == (10,)  # short records too
    assert not smooth_noise(0, 200.0, 1.0, 0.3, np.random.default_rng(0)).size
    assert not np.any(smooth_noise(50, 200.0, 0.0, 0.3, np.random.default_rng(0)))


@pytest.mark.parametrize(("rate", "cutoff"), CASES)
def test_burn_in_outlasts_the_filter_memory(rate, cutoff):
    sos = butter(2, cutoff / (rate / 2), output="sos")
    burn = noise_burn_in(sos)
    impulse = np.zeros(burn + 1)
    impulse[0] = 1.0
    h = sosfilt(sos, impulse)
    assert np.abs(h[burn:]).max() < 1e-12 * np.abs(h).max()


def test_behaviour_roll_starts_settled():
    """A driver without lateral acceleration: φ_h = φ_0 + n(t), whose first 2 s are as wide as the rest."""
    rate = 200.0
    t = np.arange(0, 60.0, 1 / rate)
    zeros = np.zeros(t.size)
    b = HeadBehaviour("driver", 1.0, 0.1, 0.7, 0.5, 2.0, 0.1)
    k = round(2.0 * rate)
    first, whole = [], []
    for seed in SEEDS:
        roll = np.degrees(simulate_behaviour_roll(t, zeros, zeros, b, np.random.default_rng(seed)))
        n = roll - b.offset_deg
        first.append(np.mean(n[:k] ** 2))
        whole.append(np.mean(n**2))
    assert np.mean(first) / np.mean(whole) == pytest.approx(1.0, abs=0.2)
    assert np.sqrt(np.mean(whole)) == pytest.approx(b.noise_deg, rel=0.05)


def test_behaviour_formulas():
    rate = 200.0
    t = np.arange(0, 30.0, 1 / rate)
    ay = 2.0 * np.sin(2 * np.pi * 0.25 * t)
    phi_v = np.radians(0.5) * ay
    quiet = {"noise_deg": 0.0, "noise_cutoff_hz": 0.5, "offset_deg": 1.0, "run_gain_sd": 0.0}
    drv = HeadBehaviour("driver", 1.2, 0.2, **quiet)
    roll = simulate_behaviour_roll(t, ay, phi_v, drv, np.random.default_rng(0))
    delayed = np.interp(t - 0.2, t, ay, left=0.0)
    assert np.allclose(np.degrees(roll), 1.0 - 1.2 * delayed, atol=1e-12)
    pas = HeadBehaviour("passenger", -0.3, 0.4, **quiet)
    roll = simulate_behaviour_roll(t, ay, phi_v, pas, np.random.default_rng(0))
    delayed = np.interp(t - 0.4, t, ay, left=0.0)
    assert np.allclose(roll, phi_v + np.radians(1.0 - 0.3 * delayed), atol=1e-12)
