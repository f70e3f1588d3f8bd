"""The SVC model against independent references: exact zeros, symmetry, the closed-form steady state
under pure translation, the author's published numbers, head-tilt physics, batch = single runs, and
input checks. (DOP853 agreement is in ``test_svc_accuracy.py``, parameter checks in
``test_svc_params.py``.)"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from msdata.errors import ParameterError
from msdata.svc import PARAMETER_SETS, simulate

G = 9.81


def _rest(n: int = 3001, dt: float = 0.01) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.arange(n) * dt
    f = np.tile([0.0, 0.0, G], (n, 1))
    return t, np.zeros((n, 3)), f


def _translation(axis: int, amp: float, freq_hz: float, T: float, dt: float = 0.01):  # type: ignore[no-untyped-def]
    t = np.arange(round(T / dt) + 1) * dt
    f = np.tile([0.0, 0.0, G], (t.size, 1))
    f[:, axis] += amp * np.sin(2 * np.pi * freq_hz * t)
    return t, np.zeros_like(f), f


# ------------------------------------------------------------------------------------------ exact zeros


@pytest.mark.parametrize("method", ["rk4", "euler"])
@pytest.mark.parametrize("name", sorted(PARAMETER_SETS))
def test_rest_gives_exactly_zero(method: str, name: str) -> None:
    t, w, f = _rest()
    res = simulate(t, w, f, params=name, method=method)
    assert np.all(res.output == 0.0)  # MSI, or MISC for the MISC set
    assert np.all(res.conflict == 0.0)
    assert res.delta_v is not None and np.all(res.delta_v == 0.0)


@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_tilted_rest_gives_exactly_zero(method: str) -> None:
    # a head tilted 20° in roll and 10° in pitch, at rest: an equilibrium built from f[0]
    g_head = Rotation.from_euler("xy", [20, 10], degrees=True).apply([0, 0, G], inverse=True)
    t, w, _ = _rest()
    f = np.tile(g_head, (t.size, 1))
    res = simulate(t, w, f, method=method)
    assert np.all(res.msi == 0.0)
    assert np.all(res.conflict == 0.0)


@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_earth_vertical_yaw_gives_exactly_zero(method: str) -> None:
    t, w, f = _rest(6001)
    w[:, 2] = 0.8 * np.sin(2 * np.pi * 0.3 * t) + 0.5  # any yaw rate about the (vertical) head z axis
    res = simulate(t, w, f, params="inoue2023", method=method)
    assert np.all(res.msi == 0.0)
    assert np.all(res.conflict == 0.0)
    assert res.delta_omega is not None
    assert np.max(np.abs(res.delta_omega[:, 2])) > 0.01  # the canals do respond; only Δv is zero


# ------------------------------------------------------------------------------ translation, closed form


def _D(p, A: float, freq_hz: float) -> float:  # type: ignore[no-untyped-def]
    W = 2 * np.pi * freq_hz
    return (1 - p.K_a) * A * W / np.sqrt((p.K_vc - p.tau_s * (1 + p.K_ac) * W**2) ** 2 + W**2)


def test_translation_is_isotropic() -> None:
    msis = []
    for axis in range(3):
        t, w, f = _translation(axis, 1.5, 0.2, 600.0)
        msis.append(simulate(t, w, f, params="inoue2023").msi)
    np.testing.assert_allclose(msis[0], msis[1], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(msis[0], msis[2], rtol=1e-9, atol=1e-12)
    assert msis[0][-1] > 1.0


@pytest.mark.parametrize(
    ("name", "A", "freq_hz", "axis"),
    [
        ("wada2018", 1.0, 0.1, 1),
        ("wada2018", 2.5, 0.2, 0),
        ("wada2018", 3.0, 0.5, 2),
        ("inoue2023", 0.5, 0.2, 2),
        ("inoue2023", 2.0, 0.05, 1),
        ("wada2018_driver", 4.0, 0.3, 1),
    ],
)
def test_translation_steady_state_closed_form(name: str, A: float, freq_hz: float, axis: int) -> None:
    p = PARAMETER_SETS[name]
    T = 7200.0
    t, w, f = _translation(axis, A, freq_hz, T)
    res = simulate(t, w, f, params=name, keep="msi")
    D = _D(p, A, freq_hz)
    # |Δv| = D·|sin(Ωt + φ)| in steady state, so mean(|Δv|²) over whole periods is D²/2 (last 20 s:
    # a whole number of periods of |Δv|² for every frequency used here)
    # a whole number of periods of |Δv|² for every frequency used here). The model sees the linear
    # interpolation of the samples, whose fundamental has the amplitude A·sinc²(Ω·dt/2): include it.
    last = slice(t.size - 2001, t.size - 1)
    half = np.pi * freq_hz * 0.01
    D_lin = D * (np.sin(half) / half) ** 2
    np.testing.assert_allclose(np.sqrt(2 * np.mean(res.conflict[last] ** 2)), D_lin, rtol=2e-6)
    assert abs(D_lin / D - 1) < 1e-4  # (so the MSI check below may use D itself)
    msi_inf = p.P_pct * (1 - 1 / np.sqrt(1 + D**2 / p.b_m_s2**2))
    for tk in (1800.0, 3600.0, 5400.0, 7200.0):
        k = round(tk / 0.01)
        x = tk / p.tau_I_s
        expect = msi_inf * (1 - (1 + x) * np.exp(-x))
        # the approximation ignores the start transient of Δv (time constant ≲ 2τ(1+K_ac)) and the 2Ω
        # ripple of H: both are far below 1 % at these times
        np.testing.assert_allclose(res.msi[k], expect, rtol=5e-3 if tk < 3600 else 1e-3)


# ----------------------------------------------------------------------------- published reference


def _author_test(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.arange(n) * 0.01
    f = np.zeros((n, 3))
    f[:, 2] = 9.81 + 9.81 * np.sqrt(2) * 0.234 * np.sin(2 * np.pi * 0.2 * t)
    return t, np.zeros_like(f), f


@pytest.mark.parametrize(("name", "published"), [("inoue2023", 70.989271), ("wada2018", 14.599819)])
def test_published_reference_with_euler(name: str, published: float) -> None:
    # t = 0 … 7200 s at 0.01 s: 720 001 samples; MSI at t = 7200 s is the state after 720 000 steps
    t, w, f = _author_test(720_001)
    res = simulate(t, w, f, params=name, method="euler", keep="msi")
    assert res.t[-1] == pytest.approx(7200.0)
    np.testing.assert_allclose(res.msi_end, published, rtol=1e-6)
    # the author's script steps once per sample *including* the last one (720 001 steps, its final value
    # is labelled 7200.01 s); reproduce that by appending one sample: also within 1e-6 of the paper
    t2, w2, f2 = _author_test(720_002)
    author = simulate(t2, w2, f2, params=name, method="euler", keep="msi").msi_end
    np.testing.assert_allclose(author, published, rtol=1e-6)
    assert author != res.msi_end


# ---------------------------------------------------------------------------------------- head tilt


def _lateral_with_head_roll(gain: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """0.2 Hz lateral sinusoid, head roll φ_h = gain·atan(a_y/g).

    Roll φ > 0 is right-hand about +x (right side down), so it turns head z toward −y. The GIA
    (0, a_y, g) leans toward +y when a_y > 0: centripetal tilt (head z toward the GIA) is gain < 0.
    """
    t = np.arange(0.0, 1800.0 + 0.005, 0.01)
    W = 2 * np.pi * 0.2
    ay = 2.0 * np.sin(W * t)
    phi = gain * np.arctan(ay / G)
    dphi = gain * (2.0 * W * np.cos(W * t) / G) / (1 + (ay / G) ** 2)
    earth_from_head = Rotation.from_euler("x", phi[:, None])
    f = earth_from_head.apply(np.column_stack([np.zeros_like(t), ay, np.full_like(t, G)]), inverse=True)
    omega = np.column_stack([dphi, np.zeros_like(t), np.zeros_like(t)])
    return t, omega, f


def test_head_roll_conventions_of_the_stimulus() -> None:
    # independent check of the stimulus: with full centripetal tilt head z is along the GIA (f_y = 0)
    _, _, f = _lateral_with_head_roll(-1.0)
    np.testing.assert_allclose(f[:, 1], 0.0, atol=1e-12)
    # a centrifugal tilt doubles-ish the lateral component seen by the head
    _, _, f_out = _lateral_with_head_roll(+1.0)
    assert np.max(f_out[:, 1]) > 1.9 * 2.0 * np.cos(np.arctan(2.0 / G)) * 0.99


@pytest.mark.parametrize("name", ["wada2018", "inoue2023"])
def test_centripetal_tilt_lowers_and_centrifugal_raises_msi(name: str) -> None:
    upright = simulate(*_lateral_with_head_roll(0.0), params=name, keep="msi").msi_end
    toward = simulate(*_lateral_with_head_roll(-0.5), params=name, keep="msi").msi_end
    away = simulate(*_lateral_with_head_roll(+0.5), params=name, keep="msi").msi_end
    assert toward < upright < away
    assert upright > 1.0


# ------------------------------------------------------------------------------------------- batches


def _stimuli(b: int, n: int = 20001) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(7)
    t = np.arange(n) * 0.01
    w = np.zeros((b, n, 3))
    f = np.zeros((b, n, 3))
    for i in range(b):
        fr = rng.uniform(0.1, 0.5, 3)
        f[i] = [0.0, 0.0, G] + rng.uniform(0.5, 2, 3) * np.sin(2 * np.pi * fr * t[:, None])
        w[i] = rng.uniform(0, 0.3, 3) * np.sin(2 * np.pi * fr[::-1] * t[:, None])
    return t, w, f


@pytest.mark.parametrize("n_jobs", [1, 2, -1])
@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_batch_equals_single_runs(n_jobs: int, method: str) -> None:
    t, w, f = _stimuli(5)
    batch = simulate(t, w, f, method=method, n_jobs=n_jobs)
    assert batch.msi.shape == (5, t.size)
    assert batch.v_s is not None and batch.v_s.shape == (5, t.size, 3)
    for i in range(5):
        one = simulate(t, w[i], f[i], method=method)
        np.testing.assert_array_equal(batch.msi[i], one.msi)
        np.testing.assert_array_equal(batch.conflict[i], one.conflict)
        assert one.delta_a is not None and batch.delta_a is not None
        np.testing.assert_array_equal(batch.delta_a[i], one.delta_a)
    assert isinstance(batch.msi_end, np.ndarray)
    np.testing.assert_array_equal(batch.msi_end, batch.msi[:, -1])
    light = simulate(t, w, f, method=method, n_jobs=n_jobs, keep="msi")
    np.testing.assert_array_equal(light.msi, batch.msi)
    assert light.v_s is None and light.delta_omega is None


# -------------------------------------------------------------------------------------- result API


def test_result_summary_and_frame() -> None:
    t, _, f = _translation(1, 2.0, 0.2, 300.0)
    f[t > 200.0, 1] = 0.0  # motion stops: MSI keeps rising for a while, then falls
    t_long = np.arange(round(1500 / 0.01) + 1) * 0.01
    f_long = np.tile([0.0, 0.0, G], (t_long.size, 1))
    f_long[: t.size] = f
    res = simulate(t_long, np.zeros_like(f_long), f_long)
    assert res.msi_peak == pytest.approx(res.msi.max())
    assert 200.0 < res.peak_time_s < 1500.0
    assert res.msi_end < res.msi_peak
    assert res.msi[0] == 0.0
    df = res.to_frame()
    assert isinstance(df, pd.DataFrame)
    assert {"t_s", "msi_pct", "conflict_m_s2", "v_s_x_m_s2", "delta_omega_z_rad_s"} <= set(df.columns)
    assert len(df) == t_long.size
    np.testing.assert_array_equal(df["msi_pct"].to_numpy(), res.msi)
    tb, wb, fb = _stimuli(2, 101)
    dfb = simulate(tb, wb, fb, keep="msi").to_frame()
    assert list(dfb.columns) == ["series", "t_s", "msi_pct", "conflict_m_s2"]
    assert len(dfb) == 202
    assert res.dt == pytest.approx(0.01)
    assert res.method == "rk4" and res.params is PARAMETER_SETS["wada2018"]
    assert not res.resampled


def test_overrides_change_the_result_and_are_recorded() -> None:
    t, w, f = _translation(1, 2.0, 0.2, 300.0)
    base = simulate(t, w, f)
    perfect = simulate(t, w, f, K_a=1.0)  # perfect efference copy of the acceleration: no conflict
    assert perfect.params.K_a == 1.0 and perfect.params.name == "wada2018+K_a=1.0"
    assert np.max(perfect.conflict) < 1e-12 < np.max(base.conflict)


# ---------------------------------------------------------------------------------- input handling


def test_resampling_with_dt() -> None:
    rng = np.random.default_rng(3)
    T = 600.0
    t_irr = np.sort(np.concatenate([[0.0, T], rng.uniform(0, T, 30000)]))
    f = np.tile([0.0, 0.0, G], (t_irr.size, 1))
    f[:, 1] = 2.0 * np.sin(2 * np.pi * 0.2 * t_irr)
    w = np.zeros_like(f)
    with pytest.raises(ParameterError, match="largest deviation"):
        simulate(t_irr, w, f)
    res = simulate(t_irr, w, f, dt=0.02)
    assert res.resampled and res.dt == 0.02
    assert any("resampled by linear interpolation" in line for line in res.log)
    np.testing.assert_allclose(np.diff(res.t), 0.02, rtol=1e-9)
    t_u, w_u, f_u = _translation(1, 2.0, 0.2, T, dt=0.02)
    ref = simulate(t_u, w_u, f_u)
    np.testing.assert_allclose(res.msi_end, ref.msi_end, rtol=2e-3)
    # dt equal to the uniform step: no resampling
    same = simulate(t_u, w_u, f_u, dt=0.02)
    assert not same.resampled
    np.testing.assert_array_equal(same.msi, ref.msi)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda t, w, f: (t[:1], w[:1], f[:1]), "n >= 2"),
        (lambda t, w, f: (t, w[:-1], f), "omega has the wrong shape"),
        (lambda t, w, f: (t, w, f[:, :2]), "f has the wrong shape"),
        (lambda t, w, f: (t, w, np.where(np.arange(t.size)[:, None] == 5, np.nan, f)), r"f\[5, 0\]"),
        (lambda t, w, f: (t, np.where(np.arange(t.size)[:, None] == 3, np.inf, w), f), "non-finite"),
        (lambda t, w, f: (t[::-1], w, f), "strictly increasing"),
        (lambda t, w, f: (np.where(np.arange(t.size) == 7, np.nan, t), w, f), "not finite"),
    ],
)
def test_bad_input_raises_clear_errors(change, match: str) -> None:  # type: ignore[no-untyped-def]
    t, w, f = _rest(50)
    with pytest.raises(ParameterError, match=match):
        simulate(*change(t, w, f))


def test_bad_options_raise_clear_errors() -> None:
    t, w, f = _rest(50)
    with pytest.raises(ParameterError, match="'rk4' or 'euler'"):
        simulate(t, w, f, method="lsoda")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="keep"):
        simulate(t, w, f, keep="some")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="n_jobs"):
        simulate(t, w, f, n_jobs=0)
    with pytest.raises(ParameterError, match="g0"):
        simulate(t, w, f, g0=[0.0, 0.0, 0.0])
    with pytest.raises(ParameterError, match="dt"):
        simulate(t, w, f, dt=-0.01)
    with pytest.raises(ParameterError, match="omega and f have different shapes"):
        simulate(t, np.zeros((2, 50, 3)), f)


@pytest.mark.parametrize("method", ["rk4", "euler"])
@pytest.mark.parametrize("k", [0, 1, 25, 48, 49])
@pytest.mark.parametrize(("name", "col"), [("omega", 0), ("omega", 2), ("f", 1), ("f", 2)])
def test_nonfinite_input_anywhere_is_reported(method: str, k: int, name: str, col: int) -> None:
    for bad in (np.nan, np.inf, -np.inf):
        t, w, f = _rest(50)
        wb, fb = np.stack([w, w, w]), np.stack([f, f, f])
        arrs = {"omega": wb, "f": fb}
        arrs[name][1, k, col] = bad
        for n_jobs in (1, 2):
            with pytest.raises(ParameterError, match=rf"{name}\[1, {k}, {col}\]"):
                simulate(t, wb, fb, method=method, n_jobs=n_jobs)
        with pytest.raises(ParameterError, match=rf"{name}\[{k}, {col}\]"):
            simulate(t, wb[1], fb[1], method=method, keep="msi")
