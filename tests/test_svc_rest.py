"""The rest after an exposure (adaptive steps, ``msdata.svc.continue_at_rest``) against SciPy's DOP853
(rtol 1e-12) on the model equations written independently in ``tests/svc_reference.py`` (from
svc-model.md and svc-misc.md), for every parameter set, MSI and MISC; the prefixes of one motion
(``simulate_exposure_ends``) against separate exposures; the fixed scheme kept for the fits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation
from svc_reference import make_misc_rhs, make_rhs

from msdata.errors import ParameterError
from msdata.svc import (
    PARAMETER_SETS,
    MISCParams,
    get_params,
    simulate,
    simulate_exposure,
    simulate_exposure_ends,
)
from msdata.svc.model import continue_at_rest

UP = np.array([0.0, 0.0, 9.81])
REST_S = 1500.0


def _lateral(scale: float = 1.0, T: float = 20.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lateral 0.25 Hz sinusoid (2.5 m/s² × scale) with the head rolling 5°/(m/s²), 100 Hz."""
    t = np.arange(0.0, T, 0.01)
    W = 2 * np.pi * 0.25
    ay = 2.5 * scale * np.sin(W * t)
    phi = np.deg2rad(5.0) * ay
    f_earth = np.column_stack([np.zeros_like(t), ay, np.full_like(t, 9.81)])
    f = Rotation.from_euler("x", phi[:, None]).apply(f_earth, inverse=True)
    omega = np.column_stack([np.gradient(phi, t), np.zeros_like(t), np.zeros_like(t)])
    return t, omega, f


def _yaw_roll(T: float = 15.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Yaw at 0.5 rad/s with a ±15° roll at 0.2 Hz, no translation, 100 Hz."""
    t = np.arange(0.0, T, 0.01)
    W = 2 * np.pi * 0.2
    phi = np.deg2rad(15) * np.sin(W * t)
    earth_from_head = Rotation.from_euler("ZX", np.column_stack([0.5 * t, phi]))
    f = earth_from_head.apply(UP, inverse=True)
    omega = Rotation.from_euler("x", phi[:, None]).apply([0.0, 0.0, 0.5], inverse=True)
    omega[:, 0] += np.deg2rad(15) * W * np.cos(W * t)
    return t, omega, f


TILTED = Rotation.from_euler("x", 10.0, degrees=True).apply(UP, inverse=True)
STIMULI = {
    "lateral + roll": (_lateral, None),
    "the same at 1/100 of the amplitude": (lambda: _lateral(0.01), None),
    "yaw + roll": (_yaw_roll, None),
    "lateral, rest at a 10° tilted head": (_lateral, TILTED),
}


@dataclass
class Reference:
    output: np.ndarray  # the output at the rest sample times
    peak: float  # largest output over the rest (the output's derivative located at its zeros)


def _reference_rhs(name: str):  # type: ignore[no-untyped-def]
    p = PARAMETER_SETS[name]
    if not isinstance(p, MISCParams):
        return make_rhs(name), (21, 22), (22,)
    values = {
        "K_a": p.K_a, "K_w": p.K_w, "K_wc": p.K_wc, "K_ac": p.K_ac, "K_vc": p.K_vc, "tau_d": p.tau_d_s,
        "tau": p.tau_s, "b": p.b_m_s2, "beta1": p.beta1_s, "beta2": p.beta2_s, "K": p.K,
    }  # fmt: skip
    return make_misc_rhs(values), (19, 21), (18, 20)


def _reference_rest(
    name: str, x_end: np.ndarray, last: tuple, rest_f: np.ndarray, dt: float, times: np.ndarray
) -> Reference:  # type: ignore[type-arg]
    """DOP853 (rtol 1e-12, atol 1e-13 of each state's size) from msdata's state at the end of the motion:
    one interval of ``dt`` with the input linear from the last sample to (0, rest_f), then the rest."""
    rhs, rate, value = _reference_rhs(name)
    x = x_end.copy()
    g_hat = slice(15, 18) if x.size == 23 else slice(12, 15)
    x[g_hat] /= PARAMETER_SETS[name].K_vc  # the kernels hold ĝ = K_vc·q (K_vc·x_vc for MISC)
    (w0, f0), zero = last, np.zeros(3)

    def ramp(tt: float, y: np.ndarray) -> list[float]:
        s = tt / dt
        return rhs(y.tolist(), list(w0 + (zero - w0) * s), list(f0 + (rest_f - f0) * s))

    atol = 1e-13 * np.abs(x) + 1e-300
    x = solve_ivp(ramp, (0.0, dt), x, method="DOP853", rtol=1e-12, atol=atol).y[:, -1]
    fr = list(rest_f)

    def at_rest(_t: float, y: np.ndarray) -> list[float]:
        return rhs(y.tolist(), [0.0, 0.0, 0.0], fr)

    def turning(_t: float, y: np.ndarray) -> float:
        return float(sum(y[i] for i in rate))

    turning.direction = -1  # type: ignore[attr-defined]
    atol = 1e-13 * np.abs(x) + 1e-300
    sol = solve_ivp(
        at_rest, (0.0, times[-1]), x, method="DOP853", rtol=1e-12, atol=atol, t_eval=times,
        events=turning,
    )  # fmt: skip
    assert sol.status == 0
    out = sum(sol.y[i] for i in value)
    peaks = [float(sum(y[i] for i in value)) for y in sol.y_events[0]]
    return Reference(np.asarray(out), max([float(out.max()), *peaks]))


@pytest.mark.parametrize("stimulus", list(STIMULI))
@pytest.mark.parametrize("name", list(PARAMETER_SETS))
def test_rest_matches_dop853(name: str, stimulus: str) -> None:
    """Every rest sample and the rest's peak within 1e-7 of the peak (the requirement is 1e-6; measured:
    a few 1e-9), from large and small exposures and a rest whose gravity differs from the motion's."""
    make, tilt = STIMULI[stimulus]
    t, omega, f = make()
    rest_f = f[-1] * 0 + (UP if tilt is None else tilt)
    e = simulate_exposure(t, omega, f, g0=UP, rest_f=rest_f, params=name, rest_s=REST_S)
    assert e.rest_scheme == "adaptive" and e.rest_dt_s == 0.05
    motion = simulate(t, omega, f, params=name, g0=UP, keep=get_params(name).quantity)
    assert motion.state_end is not None
    times = e.t_rest - (t[-1] + 0.01)  # after the ramp interval
    ref = _reference_rest(name, motion.state_end, (omega[-1], f[-1]), rest_f, 0.01, times)
    assert ref.peak > 0
    peak = float(e.output_rest.max())
    assert abs(peak / ref.peak - 1.0) <= 1e-7, (peak, ref.peak)
    assert np.max(np.abs(e.output_rest - ref.output)) <= 1e-7 * ref.peak


@pytest.mark.parametrize("name", ["wada2018", "inoue2025_misc"])
def test_adaptive_and_fixed_rests_agree(name: str) -> None:
    """The fixed RK4 steps of 0.05 s (kept for the fits' fast path) and the adaptive rest give the same
    exposure to 1e-6: the same times, the motion bit for bit, the rest within its error."""
    t, omega, f = _lateral()
    kw = {"g0": UP, "rest_f": UP, "params": name, "rest_s": REST_S}
    a = simulate_exposure(t, omega, f, **kw)  # type: ignore[arg-type]
    b = simulate_exposure(t, omega, f, rest_scheme="fixed", **kw)  # type: ignore[arg-type]
    assert b.rest_scheme == "fixed"
    np.testing.assert_array_equal(a.t_rest, b.t_rest)
    np.testing.assert_array_equal(a.output, b.output)
    np.testing.assert_allclose(a.output_rest, b.output_rest, rtol=0, atol=1e-6 * b.peak)
    assert a.peak == pytest.approx(b.peak, rel=1e-6)
    assert abs(a.peak_time_s - b.peak_time_s) < 2.0  # a flat maximum: the sample of the largest value


def test_euler_rest_keeps_the_motion_step() -> None:
    t, omega, f = _lateral(T=5.0)
    e = simulate_exposure(t, omega, f, g0=UP, rest_f=UP, rest_s=3.0, method="euler")
    assert e.rest_scheme == "fixed" and e.rest_dt_s == pytest.approx(0.01)


def test_rest_at_the_equilibrium_stays_exactly_there() -> None:
    """From the rest equilibrium with no sickness the output stays exactly 0 (every derivative is 0)."""
    for name in PARAMETER_SETS:
        t = np.arange(0.0, 2.0, 0.01)
        still = np.tile(TILTED, (t.size, 1))
        e = simulate_exposure(t, np.zeros_like(still), still, g0=TILTED, rest_f=TILTED, params=name)
        assert e.peak == 0.0 and not np.any(e.output_rest), name


def test_continue_at_rest_checks_its_arguments() -> None:
    x = simulate(*_lateral(T=2.0), g0=UP, keep="msi").state_end
    with pytest.raises(ParameterError, match="field 'state'"):
        continue_at_rest(np.zeros(5), UP, 0.05, 10)
    with pytest.raises(ParameterError, match="field 'step'"):
        continue_at_rest(x, UP, 0.0, 10)
    with pytest.raises(ParameterError, match="field 'n'"):
        continue_at_rest(x, UP, 0.05, 0)
    with pytest.raises(ParameterError, match="field 'f'"):
        continue_at_rest(x, [0.0, np.nan, 9.81], 0.05, 10)
    with pytest.raises(ParameterError, match="field 'rest_scheme'"):
        simulate_exposure(*_lateral(T=2.0), g0=UP, rest_f=UP, rest_scheme="rk45")  # type: ignore[arg-type]


# ------------------------------------------------------------------------------ prefixes of one motion


@pytest.mark.parametrize("name", ["inoue2023", "inoue2025_misc"])
def test_prefixes_equal_separate_exposures(name: str) -> None:
    """A window and the same window with its end 0.5 s earlier and later, from one integration of the
    motion, equal three separate exposures to rounding (1e-12)."""
    t, omega, f = _lateral(T=20.5)
    g = Rotation.from_euler("x", np.linspace(0.0, 0.1, t.size)[:, None]).apply(UP, inverse=True)
    ends = [t.size - 100, t.size - 50, t.size]
    got = simulate_exposure_ends(
        t, omega, f, g0=g[0], ends=ends, rest_f=[g[e - 1] for e in ends], params=name, rest_s=600.0
    )
    for e, x in zip(ends, got, strict=True):
        want = simulate_exposure(t[:e], omega[:e], f[:e], g0=g[0], rest_f=g[e - 1], params=name, rest_s=600.0)
        np.testing.assert_array_equal(x.t, want.t)
        np.testing.assert_array_equal(x.t_rest, want.t_rest)
        np.testing.assert_allclose(x.output, want.output, rtol=1e-12, atol=0)
        np.testing.assert_allclose(x.output_rest, want.output_rest, rtol=1e-12, atol=0)
        assert (x.end, x.peak, x.peak_time_s) == pytest.approx(
            (want.end, want.peak, want.peak_time_s), rel=1e-12
        )
        np.testing.assert_array_equal(x.rest_f, want.rest_f)


def test_prefix_ends_are_checked() -> None:
    t, omega, f = _lateral(T=2.0)
    for ends, rests in (([100, 50], [UP, UP]), ([1], [UP]), ([t.size + 1], [UP]), ([100, 150], [UP])):
        with pytest.raises(ParameterError, match="field 'ends'"):
            simulate_exposure_ends(t, omega, f, g0=UP, ends=ends, rest_f=rests)
    bent = t.copy()
    bent[50:] += 0.003
    with pytest.raises(ParameterError, match="not uniform"):
        simulate_exposure_ends(bent, omega, f, g0=UP, ends=[100], rest_f=[UP])
