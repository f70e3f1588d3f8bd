"""The MISC structure of the SVC model (Inoue, Dang, Liu et al. 2025, ``inoue2025_misc``) against
independent references: the published Euler values (checked by the spec's author against the first
author's MATLAB code under GNU Octave), SciPy's DOP853 on a right-hand side written here from the spec
(svc-misc.md; no code shared with msdata), the closed form of the symptom stage under pure translation,
exact zeros at rest, the initialisation options, the result API and parameter validation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import DOP853
from scipy.linalg import expm
from scipy.spatial.transform import Rotation
from svc_reference import make_misc_rhs

from msdata.errors import ParameterError, QuantityError
from msdata.svc import MISC_PARAMETER_FIELDS, PARAMETER_SETS, MISCParams, get_params, simulate

G = 9.81
NAME = "inoue2025_misc"
# the paper's averaged set, typed in from the paper / spec (not read from msdata)
PAPER = {
    "K_a": 0.1, "K_w": 0.1, "K_wc": 10.0, "K_ac": 0.5, "K_vc": 5.0, "tau_d": 7.0, "tau": 2.0,
    "b": 1.9, "beta1": 23.9, "beta2": 277.0, "K": 5.97,
}  # fmt: skip


def _vertical(n: int, dt: float = 0.01) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The author's test stimulus: f = (0, 0, g + g·√2·0.234·sin(2π·0.2·t)), ω = 0."""
    t = np.arange(n) * dt
    f = np.zeros((n, 3))
    f[:, 2] = G + G * np.sqrt(2) * 0.234 * np.sin(2 * np.pi * 0.2 * t)
    return t, np.zeros_like(f), f


# ------------------------------------------------------------------------------ published reference


def test_published_reference_7200_s_with_euler() -> None:
    # the reference is the author's step count: one Euler step per input sample *including* the last
    # (720 001 steps for t = 0 … 7200 s); msdata's output k is the state at t_k (after k steps), so the
    # author's value is msdata's at one appended sample (as for the MSI sets in test_svc.py)
    t, w, f = _vertical(720_002)
    res = simulate(t, w, f, params=NAME, method="euler", init="converge", keep="misc")
    assert res.misc_end == pytest.approx(1.755532, abs=1e-6)
    # at t = 7200 s itself (720 000 steps) the value is 3.4e-6 lower: the published digits pin the count
    own = simulate(t[:-1], w[:-1], f[:-1], params=NAME, method="euler", init="converge", keep="misc")
    assert own.t[-1] == pytest.approx(7200.0)
    assert abs(own.misc_end - 1.755532) > 2e-6
    # the exact equilibrium (the default) gives the same digits: converging from it changes nothing
    eq = simulate(t, w, f, params=NAME, method="euler", keep="misc")
    assert eq.misc_end == res.misc_end


def test_published_reference_300_s_after_10_min_initialisation() -> None:
    t, w, f = _vertical(30_002)  # 300 s, the author's count of 30 001 steps
    res = simulate(t, w, f, params=NAME, method="euler", init="converge", converge_s=600.0, keep="misc")
    assert res.misc_end == pytest.approx(0.421748130171, abs=1e-9)
    assert any("converged from the rest equilibrium" in line for line in res.log)


# ------------------------------------------------------------------------------ DOP853, written here


_misc_rhs = make_misc_rhs(PAPER)


def _on_interval(t0: float, h: float, w: tuple[list[float], list[float]], f: tuple[list[float], list[float]]):  # type: ignore[no-untyped-def]
    """The right-hand side on one sample interval, the input linear in time between its two samples."""
    (w0, w1), (f0, f1) = w, f

    def fun(tt: float, y: np.ndarray) -> list[float]:
        s = (tt - t0) / h
        return _misc_rhs(
            y.tolist(),
            [w0[i] + (w1[i] - w0[i]) * s for i in range(3)],
            [f0[i] + (f1[i] - f0[i]) * s for i in range(3)],
        )

    return fun


def _dop853(t: np.ndarray, omega: np.ndarray, f: np.ndarray) -> np.ndarray:
    """States (n, 22) at the samples; the input linear between samples, DOP853 restarted on each
    interval (the input has a kink at every sample), rtol 1e-10, atol 1e-12."""
    g0 = f[0]
    x = np.zeros(22)
    x[3:6] = x[6:9] = x[15:18] = g0
    x[12:15] = g0 / PAPER["K_vc"]
    out = np.empty((t.size, 22))
    out[0] = x
    om, fl = omega.tolist(), f.tolist()
    for k in range(t.size - 1):
        t0, t1 = float(t[k]), float(t[k + 1])
        fun = _on_interval(t0, t1 - t0, (om[k], om[k + 1]), (fl[k], fl[k + 1]))
        sol = DOP853(fun, t0, x, t1, rtol=1e-10, atol=1e-12, first_step=t1 - t0)
        while sol.status == "running":
            sol.step()
        assert sol.status == "finished"
        x = sol.y
        out[k + 1] = x
    return out


def _lateral_with_roll(rate_hz: float, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lateral 0.2 Hz sinusoid (3 m/s² peak), head rolled away from the centre by 4°/(m/s²)."""
    t = np.arange(round(T * rate_hz) + 1) / rate_hz
    W = 2 * np.pi * 0.2
    ay = 3.0 * np.sin(W * t)
    phi = np.deg2rad(4.0) * ay  # roll > 0 = right side down, away from the GIA when a_y > 0
    dphi = np.deg2rad(4.0) * 3.0 * W * np.cos(W * t)
    f = Rotation.from_euler("x", phi[:, None]).apply(
        np.column_stack([0 * t, ay, np.full_like(t, G)]), inverse=True
    )
    return t, np.column_stack([dphi, 0 * t, 0 * t]), f


def _yaw_pitch(rate_hz: float, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Constant yaw 0.6 rad/s with ±10° pitch at 0.25 Hz, no translation (f = gravity in head axes)."""
    t = np.arange(round(T * rate_hz) + 1) / rate_hz
    W = 2 * np.pi * 0.25
    th, dth = np.deg2rad(10) * np.sin(W * t), np.deg2rad(10) * W * np.cos(W * t)
    earth_from_head = Rotation.from_euler("ZY", np.column_stack([0.6 * t, th]))  # Rz(ψ)·Ry(θ)
    f = earth_from_head.apply([0.0, 0.0, G], inverse=True)
    omega = Rotation.from_euler("y", th[:, None]).apply([0.0, 0.0, 0.6], inverse=True)
    omega[:, 1] += dth
    return t, omega, f


CASES = [
    ("vertical sinusoid 100 Hz", lambda: _vertical(6001)),
    ("lateral sinusoid + head roll 20 Hz", lambda: _lateral_with_roll(20.0, 300.0)),
    ("yaw + pitch rotation 50 Hz", lambda: _yaw_pitch(50.0, 120.0)),
]


@pytest.mark.parametrize("make", [c[1] for c in CASES], ids=[c[0] for c in CASES])
def test_rk4_matches_dop853(make) -> None:  # type: ignore[no-untyped-def]
    t, omega, f = make()
    ref = _dop853(t, omega, f)
    misc_ref = ref[:, 18] + ref[:, 20]
    res = simulate(t, omega, f, params=NAME)
    assert res.misc is not None and res.v_s is not None
    assert misc_ref[-1] > 1e-4  # the stimulus really provokes something
    assert abs(res.misc[-1] / misc_ref[-1] - 1) <= 1e-6
    assert np.max(np.abs(res.misc - misc_ref)) <= 1e-6 * np.max(misc_ref)
    conflict_ref = np.linalg.norm(ref[:, 3:6] - ref[:, 6:9], axis=1)
    # (measured: ≤ 2e-9 of the largest conflict at 100 and 50 Hz, 1.1e-6 at 20 Hz: RK4's error ∝ dt⁴)
    assert np.max(np.abs(res.conflict - conflict_ref)) <= 1e-5 * np.max(conflict_ref)
    np.testing.assert_allclose(res.v_s, ref[:, 3:6], rtol=0, atol=1e-6)
    # Euler at the same step is much further off (why it is not the default)
    eul = simulate(t, omega, f, params=NAME, method="euler", keep="misc")
    assert abs(eul.misc_end / misc_ref[-1] - 1) > 100 * abs(res.misc[-1] / misc_ref[-1] - 1)


# ----------------------------------------------------------------------- translation, closed form


def _symptoms_closed_form(H_mean: float, times: np.ndarray) -> np.ndarray:
    """MISC(t) of the symptom stage driven by the constant H̄ from rest: the linear system
    (u_s, u̇_s, u_f, u̇_f, 1) solved by its matrix exponential (u_f driven by K·H̄·u_s)."""
    b1, b2, K = PAPER["beta1"], PAPER["beta2"], PAPER["K"]
    A = np.zeros((5, 5))
    A[0, 1] = 1.0
    A[1] = [-1 / b2**2, -2 / b2, 0.0, 0.0, H_mean / b2**2]
    A[2, 3] = 1.0
    A[3] = [K * H_mean / b1**2, 0.0, -1 / b1**2, -2 / b1, 0.0]
    z0 = np.array([0.0, 0.0, 0.0, 0.0, 1.0])
    return np.array([(expm(A * tk) @ z0)[[0, 2]].sum() for tk in times])


def test_translation_symptom_stage_closed_form() -> None:
    # ω = 0: the translational loop is linear, Δv(s)/a(s) = (1 − K_a)s / (τ(1 + K_ac)s² + s + K_vc), so
    # |Δv| = D·|sin(Ωt + φ)| in steady state and the mean Hill value is H̄ = 1 − 1/√(1 + D²/b²); with
    # β₂, β₁ ≫ 1/Ω the stage sees H̄ (its 2Ω ripple is filtered by (2Ωβ)² > 3e3)
    P = PAPER
    A, freq, dt = 2.5, 0.2, 0.01
    t = np.arange(round(3600 / dt) + 1) * dt
    f = np.tile([0.0, 0.0, G], (t.size, 1))
    f[:, 1] += A * np.sin(2 * np.pi * freq * t)
    res = simulate(t, np.zeros_like(f), f, params=NAME, keep="misc")
    W = 2 * np.pi * freq
    D = (1 - P["K_a"]) * A * W / np.sqrt((P["K_vc"] - P["tau"] * (1 + P["K_ac"]) * W**2) ** 2 + W**2)
    last = slice(t.size - 2001, t.size - 1)
    half = np.pi * freq * dt  # the model sees the linear interpolation: fundamental A·sinc²(Ω dt/2)
    np.testing.assert_allclose(
        np.sqrt(2 * np.mean(res.conflict[last] ** 2)), D * (np.sin(half) / half) ** 2, rtol=2e-6
    )
    H_mean = 1 - 1 / np.sqrt(1 + D**2 / P["b"] ** 2)
    times = np.array([1800.0, 2700.0, 3600.0])
    expect = _symptoms_closed_form(H_mean, times)
    assert res.misc is not None
    got = res.misc[np.round(times / dt).astype(int)]
    # the closed form ignores the start transient of Δv (H reaches H̄ after ≈ 30 s: 1.6e-4 of MISC at
    # 1800 s) and the 2Ω ripple that the fast path passes to u_f (≈ K·ΔH/(2Ωβ₁)², 1e-4 of MISC)
    np.testing.assert_allclose(got, expect, rtol=1e-3)
    assert expect[-1] == pytest.approx(H_mean + P["K"] * H_mean**2, rel=0.05)  # nearly saturated


# --------------------------------------------------------------------------------- rest and init


def _rest(n: int = 3001, g_head: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.arange(n) * 0.01
    f = np.tile(np.array([0.0, 0.0, G]) if g_head is None else g_head, (n, 1))
    return t, np.zeros((n, 3)), f


@pytest.mark.parametrize("init", ["equilibrium", "converge"])
@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_rest_gives_exactly_zero(method: str, init: str) -> None:
    tilted = Rotation.from_euler("xy", [25, -10], degrees=True).apply([0, 0, G], inverse=True)
    for g_head in (None, tilted):
        t, w, f = _rest(g_head=g_head)
        res = simulate(t, w, f, params=NAME, method=method, init=init)  # type: ignore[arg-type]
        assert res.misc is not None and np.all(res.misc == 0.0)
        assert np.all(res.conflict == 0.0)
    # yaw about the vertical head z axis: the canals respond, the vertical conflict stays exactly 0
    t, w, f = _rest(6001)
    w[:, 2] = 0.8 * np.sin(2 * np.pi * 0.3 * t) + 0.5
    res = simulate(t, w, f, params=NAME, method=method, init=init)  # type: ignore[arg-type]
    assert res.misc is not None and np.all(res.misc == 0.0)
    assert res.delta_omega is not None and np.max(np.abs(res.delta_omega[:, 2])) > 0.01


@pytest.mark.parametrize("name", sorted(PARAMETER_SETS))
def test_converging_from_the_equilibrium_changes_nothing(name: str) -> None:
    t, w, f = _lateral_with_roll(50.0, 120.0)
    for g0 in (None, "upright"):
        eq = simulate(t, w, f, params=name, g0=g0)
        conv = simulate(t, w, f, params=name, g0=g0, init="converge")
        np.testing.assert_array_equal(conv.output, eq.output)
        assert conv.v_s is not None and eq.v_s is not None
        np.testing.assert_array_equal(conv.v_s, eq.v_s)
        assert conv.init == "converge" and eq.init == "equilibrium"
        assert np.max(eq.output) > 0


def test_converging_kernel_settles_a_disturbed_state() -> None:
    # the converging run itself (private kernel): from a disturbed state, 30 min of Euler must reach the
    # rest equilibrium of the spec (v_s = v̂_s = K_vc·x_vc = g0, canal states 0); from the rest state it
    # stops after one step that changed nothing
    from msdata.svc import _kernels, _kernels_misc

    g0 = np.array([[0.0, 0.0, G]])
    c = _kernels_misc.constants(PARAMETER_SETS[NAME].as_array())
    rest = _kernels_misc.MISC.rest_state(g0)[0]
    x = rest.copy()
    assert _kernels.settle(c, x, 0.01, 180_000) == (1, 0.0)
    np.testing.assert_array_equal(x, rest)
    x[3:6] += [0.4, -0.3, 0.2]  # v_s
    x[0:3] += [0.05, 0.0, -0.02]  # canal
    steps, change = _kernels.settle(c, x, 0.01, 180_000)
    assert steps == 180_000 and 0 < change < 1e-9
    # the slowest mode is the internal canal, x̂_scc ∝ exp(−t/(τ_d(1 + K_ωc))) = exp(−t/77 s)
    np.testing.assert_allclose(x[:18], rest[:18], rtol=0, atol=1e-8)
    assert x[20] > 0  # the disturbance did provoke the slow path (simulate resets it to 0 afterwards)


def test_init_options_are_checked() -> None:
    t, w, f = _rest(50)
    with pytest.raises(ParameterError, match="init"):
        simulate(t, w, f, params=NAME, init="warm")  # type: ignore[arg-type]
    for bad in (0.0, -5.0, math.nan, "long"):
        with pytest.raises(ParameterError, match="converge_s"):
            simulate(t, w, f, params=NAME, init="converge", converge_s=bad)  # type: ignore[arg-type]


# ----------------------------------------------------------------------------------- result API


def test_misc_result_does_not_pass_for_an_msi() -> None:
    t, w, f = _lateral_with_roll(50.0, 60.0)
    res = simulate(t, w, f, params=NAME)
    assert res.quantity == "misc" and res.misc is res.output
    assert getattr(res, "msi", None) is None
    for attr in ("msi", "msi_end", "msi_peak"):
        with pytest.raises(QuantityError, match="holds MISC, not MSI"):
            getattr(res, attr)
    assert res.misc_end == res.misc[-1] > 0
    assert res.misc_peak == np.max(res.misc)
    assert res.peak_time_s == res.t[np.argmax(res.misc)]
    df = res.to_frame()
    assert "misc" in df.columns and "msi_pct" not in df.columns
    np.testing.assert_array_equal(df["misc"].to_numpy(), res.misc)
    assert any("MISC structure" in line for line in res.log)
    msi = simulate(t, w, f, params="inoue2023")
    assert msi.quantity == "msi" and msi.misc is None
    with pytest.raises(QuantityError, match="holds MSI, not MISC"):
        _ = msi.misc_end


def test_keep_names_the_sets_own_output() -> None:
    t, w, f = _lateral_with_roll(50.0, 60.0)
    light = simulate(t, w, f, params=NAME, keep="misc")
    full = simulate(t, w, f, params=NAME)
    assert light.v_s is None and light.delta_omega is None
    assert light.misc is not None and full.misc is not None
    np.testing.assert_array_equal(light.misc, full.misc)
    with pytest.raises(ParameterError, match="'all' or 'misc'"):
        simulate(t, w, f, params=NAME, keep="msi")
    with pytest.raises(ParameterError, match="'all' or 'msi'"):
        simulate(t, w, f, keep="misc")


@pytest.mark.parametrize("n_jobs", [1, 2])
@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_batch_equals_single_runs(method: str, n_jobs: int) -> None:
    series = [_lateral_with_roll(50.0, 40.0), _yaw_pitch(50.0, 40.0), _vertical(2001, 0.02)]
    t = series[0][0]
    wb = np.stack([s[1] for s in series])
    fb = np.stack([s[2] for s in series])
    batch = simulate(t, wb, fb, params=NAME, method=method, n_jobs=n_jobs)  # type: ignore[arg-type]
    assert batch.misc is not None and batch.misc.shape == (3, t.size)
    for i in range(3):
        one = simulate(t, wb[i], fb[i], params=NAME, method=method)  # type: ignore[arg-type]
        assert one.misc is not None and one.delta_a is not None and batch.delta_a is not None
        np.testing.assert_array_equal(batch.misc[i], one.misc)
        np.testing.assert_array_equal(batch.delta_a[i], one.delta_a)
    np.testing.assert_array_equal(batch.misc_end, batch.misc[:, -1])


def test_g0_options() -> None:
    # a head held tilted by 20° from the start: g0 = f[0] is the rest of that posture (MISC ≡ 0), the
    # upright g0 is not (the model sees a tilt step and gets sick a little)
    g_head = Rotation.from_euler("x", 20, degrees=True).apply([0, 0, G], inverse=True)
    t, w, f = _rest(12001, g_head)
    assert simulate(t, w, f, params=NAME).misc_end == 0.0
    upright = simulate(t, w, f, params=NAME, g0="upright")
    np.testing.assert_allclose(upright.g0, [0.0, 0.0, 9.81])
    assert upright.misc_end > 0
    given = simulate(t, w, f, params=NAME, g0=[0.0, 0.0, 9.81])
    np.testing.assert_array_equal(given.output, upright.output)


# ---------------------------------------------------------------------------------- parameters


def test_overrides_and_user_sets() -> None:
    p = get_params(NAME, b_m_s2=2.5)
    assert isinstance(p, MISCParams) and p.b_m_s2 == 2.5 and p.K == 5.97
    assert p.name == "inoue2025_misc+b_m_s2=2.5"
    assert PARAMETER_SETS[NAME].b_m_s2 == 1.9
    mine = get_params({**PARAMETER_SETS[NAME].to_dict(), "K": 0.0, "name": "slow only"})
    assert isinstance(mine, MISCParams) and mine.name == "slow only"
    t, w, f = _lateral_with_roll(50.0, 120.0)
    slow = simulate(t, w, f, params=mine, keep="misc")
    full = simulate(t, w, f, params=NAME, beta1_s=23.9, keep="misc")
    assert slow.misc is not None and full.misc is not None
    assert 0 < slow.misc_end < full.misc_end  # K = 0 removes the fast path
    # a larger b (less sensitive) lowers MISC
    assert simulate(t, w, f, params=NAME, b_m_s2=3.8, keep="misc").misc_end < full.misc_end


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("b_m_s2", 0.0, "(0, ∞)"),
        ("beta1_s", -1.0, "(0, ∞)"),
        ("beta2_s", math.inf, "(0, ∞)"),
        ("tau_s", 0.0, "(0, ∞)"),
        ("tau_d_s", math.nan, "(0, ∞)"),
        ("K_vc", 0.0, "(0, ∞)"),
        ("K", -0.5, "[0, ∞)"),
        ("K_ac", -1.0, "[0, ∞)"),
    ],
)
def test_invalid_values_name_parameter_range_and_value(field: str, value: float, expected: str) -> None:
    with pytest.raises(ParameterError) as err:
        get_params(NAME, **{field: value})
    msg = str(err.value)
    assert field in msg and expected in msg and repr(float(value)) in msg
    with pytest.raises(ParameterError, match=field):
        MISCParams(**{**PARAMETER_SETS[NAME].to_dict(), field: value})


def test_unknown_and_missing_fields() -> None:
    with pytest.raises(ParameterError, match="tau_a_s"):
        get_params(NAME, tau_a_s=190.0)  # the MISC canal has no adaptation
    with pytest.raises(ParameterError, match="K"):
        get_params(NAME, K="5")
    with pytest.raises(ParameterError, match="missing"):
        get_params({"beta1_s": 20.0, "K": 1.0})
    # the kernel reads the parameter array in this order (_kernels_misc.constants)
    assert MISC_PARAMETER_FIELDS == (
        "K_a", "K_w", "K_wc", "K_vc", "K_ac", "tau_s", "tau_d_s", "b_m_s2", "beta1_s", "beta2_s", "K",
    )  # fmt: skip
