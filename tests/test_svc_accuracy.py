"""The accurate method (RK4) against SciPy's DOP853 on the same continuous-time model.

The reference (``tests/svc_reference.py``) is written independently from ``docs/svc.md`` / svc-model.md,
with no code shared with msdata; the input is the linear interpolation of the samples, the same
continuous-time problem the fast method approximates.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from svc_reference import reference, reference_exposure

from msdata.svc import simulate, simulate_exposure


def _vertical(rate_hz: float, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.arange(0.0, T + 0.5 / rate_hz, 1.0 / rate_hz)
    f = np.zeros((t.size, 3))
    f[:, 2] = 9.81 + 9.81 * np.sqrt(2) * 0.234 * np.sin(2 * np.pi * 0.2 * t)
    return t, np.zeros_like(f), f


def _lateral_with_roll(rate_hz: float, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lateral 0.25 Hz sinusoid (2.5 m/s² peak) in the vehicle, head rolled centrifugally by 5°/(m/s²)."""
    t = np.arange(0.0, T + 0.5 / rate_hz, 1.0 / rate_hz)
    W = 2 * np.pi * 0.25
    ay = 2.5 * np.sin(W * t)
    phi = np.deg2rad(5.0) * ay  # > 0 (right side down) when a_y > 0: away from the GIA
    dphi = np.deg2rad(5.0) * 2.5 * W * np.cos(W * t)
    earth_from_head = Rotation.from_euler("x", phi[:, None])
    f_earth = np.column_stack([np.zeros_like(t), ay, np.full_like(t, 9.81)])
    f = earth_from_head.apply(f_earth, inverse=True)
    omega = np.column_stack([dphi, np.zeros_like(t), np.zeros_like(t)])
    return t, omega, f


def _yaw_roll(rate_hz: float, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Constant yaw 0.5 rad/s plus ±15° roll at 0.2 Hz, no translation (f = gravity in head axes)."""
    t = np.arange(0.0, T + 0.5 / rate_hz, 1.0 / rate_hz)
    W = 2 * np.pi * 0.2
    psi, dpsi = 0.5 * t, 0.5
    phi, dphi = np.deg2rad(15) * np.sin(W * t), np.deg2rad(15) * W * np.cos(W * t)
    earth_from_head = Rotation.from_euler("ZX", np.column_stack([psi, phi]))  # Rz(ψ)·Rx(φ)
    f = earth_from_head.apply([0.0, 0.0, 9.81], inverse=True)
    omega = Rotation.from_euler("x", phi[:, None]).apply([0.0, 0.0, dpsi], inverse=True)
    omega[:, 0] += dphi
    return t, omega, f


CASES = [
    ("vertical sinusoid 100 Hz", _vertical, 100.0, 30.0, "inoue2023"),
    ("lateral sinusoid + head roll 20 Hz", _lateral_with_roll, 20.0, 200.0, "wada2018"),
    ("yaw + roll rotation 50 Hz", _yaw_roll, 50.0, 60.0, "wada2018_driver"),
]


@pytest.mark.parametrize(("label", "make", "rate", "T", "name"), CASES, ids=[c[0] for c in CASES])
def test_rk4_matches_dop853(label: str, make, rate: float, T: float, name: str) -> None:  # type: ignore[no-untyped-def]
    t, omega, f = make(rate, T)
    ref = reference(t, omega, f, name)
    res = simulate(t, omega, f, params=name)
    msi_ref = ref[:, 22]
    conflict_ref = np.linalg.norm(ref[:, 6:9] - ref[:, 9:12], axis=1)
    assert msi_ref[-1] > 1e-4  # the stimulus really provokes something
    np.testing.assert_allclose(res.msi[-1], msi_ref[-1], rtol=1e-3)
    # the whole trajectory, not only the end value
    assert np.max(np.abs(res.conflict - conflict_ref)) <= 1e-3 * np.max(conflict_ref)
    assert np.max(np.abs(res.msi - msi_ref)) <= 1e-3 * np.max(msi_ref)
    np.testing.assert_allclose(res.v_s, ref[:, 6:9], rtol=0, atol=1e-6)
    # Euler at the same step is much further off (documents why it is not the default)
    eul = simulate(t, omega, f, params=name, method="euler")
    assert abs(eul.msi[-1] / msi_ref[-1] - 1) > 10 * abs(res.msi[-1] / msi_ref[-1] - 1)


@pytest.mark.parametrize(("label", "make", "rate", "T", "name"), CASES, ids=[c[0] for c in CASES])
def test_exposure_with_rest_matches_dop853(label: str, make, rate: float, T: float, name: str) -> None:  # type: ignore[no-untyped-def]
    """simulate_exposure (RK4 motion, coarse RK4 rest) against the independent reference with the same
    boundaries: start at the rest equilibrium of a tilted gravity (not f[0]), rest at another one."""
    t, omega, f = make(rate, min(T, 30.0))
    g0 = Rotation.from_euler("x", 4.0, degrees=True).apply([0.0, 0.0, 9.81], inverse=True)
    rest_f = Rotation.from_euler("y", -3.0, degrees=True).apply([0.0, 0.0, 9.81], inverse=True)
    end_ref, peak_ref = reference_exposure(t, omega, f, name, g0=g0, rest_f=rest_f, rest_s=1500.0)
    e = simulate_exposure(t, omega, f, g0=g0, rest_f=rest_f, params=name, rest_s=1500.0)
    assert peak_ref > 10 * end_ref > 0
    assert e.msi_end == pytest.approx(end_ref, rel=1e-6)
    assert e.msi_peak == pytest.approx(peak_ref, rel=1e-6)


def test_the_rest_holds_rest_f_not_the_last_sample_of_f() -> None:
    """A record that ends while the car still accelerates (a_x = 2.5 m/s² at the last sample, head
    upright, no rotation), then the car stopped: the rest is at gravity (``rest_f`` = g0), not at the
    last, accelerated, f. The independent reference with ``rest_f`` = g0 reproduces simulate_exposure to
    1e-6; the reference holding the last f instead peaks at 0.032 % instead of 0.111 % (the stop is a
    step of f at the end of the motion), so a rest at the wrong input cannot pass."""
    rate = 20.0
    t = np.arange(0.0, 20.0 + 0.5 / rate, 1.0 / rate)
    u = np.clip((t - 8.0) / 10.0, 0.0, 1.0)
    f = np.zeros((t.size, 3))
    f[:, 0] = 2.5 * u * u * (3.0 - 2.0 * u)  # speeding up from 8 s on, still at 2.5 m/s² at the end
    f[:, 1] = 1.5 * np.sin(2 * np.pi * 0.3 * t)
    f[:, 2] = 9.81
    omega = np.zeros_like(f)
    g0 = np.array([0.0, 0.0, 9.81])
    end_ref, peak_ref = reference_exposure(t, omega, f, "wada2018", g0=g0, rest_f=g0, rest_s=1500.0)
    _, peak_held = reference_exposure(t, omega, f, "wada2018", g0=g0, rest_f=f[-1], rest_s=1500.0)
    assert abs(peak_held / peak_ref - 1.0) > 0.5  # the two rests differ measurably
    e = simulate_exposure(t, omega, f, g0=g0, rest_f=g0, params="wada2018", rest_s=1500.0)
    np.testing.assert_array_equal(e.rest_f, g0)
    assert e.msi_end == pytest.approx(end_ref, rel=1e-6)
    assert e.msi_peak == pytest.approx(peak_ref, rel=1e-6)
    # at rest at gravity the model relaxes towards its equilibrium: the MSI falls again after its peak
    assert e.msi_rest[-1] < 0.9 * e.msi_peak
