"""An independent high-accuracy integration of the 6-DOF SVC model, for tests.

Written from ``docs/svc.md`` / svc-model.md without any code shared with msdata (the q-form of the spec,
ĝ = K_vc·q, plain Python floats; only the parameter values are read from msdata). The input is the
linear interpolation of the samples, so the right-hand side has a kink at every sample; :func:`reference`
therefore restarts SciPy's ``DOP853`` (rtol 1e-10, atol 1e-12) on each sample interval, inside which the
model is smooth: the same continuous-time problem msdata's RK4 approximates. :func:`reference_exposure`
adds the boundaries of an exposure: the rest equilibrium of a given gravity at the start, and after the
motion a rest (ω = 0, constant f) reached by one linear-input interval, integrated as one smooth segment,
with the MSI peak located exactly (the zero of dMSI/dt, a solver event).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.integrate import DOP853, solve_ivp

from msdata.svc import PARAMETER_SETS

Rhs = Callable[[list[float], list[float], list[float]], list[float]]


def _cross(a: list[float], b: list[float]) -> list[float]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def make_rhs(name: str) -> Rhs:
    """dx/dt of the 23 states x_c, y_c, v_s, v̂_s, x̂_c, q, g, dMSI/dt, MSI for input ω, f."""
    p = PARAMETER_SETS[name]
    Ka, Kw, Kwc, Kvc, Kac = p.K_a, p.K_w, p.K_wc, p.K_vc, p.K_ac
    tau, td, ta, b2, tI, P = p.tau_s, p.tau_d_s, p.tau_a_s, p.b_m_s2**2, p.tau_I_s, p.P_pct
    al, be = 1 / td + 1 / ta, 1 / (td * ta)
    r3 = range(3)

    def rhs(x: list[float], w: list[float], ff: list[float]) -> list[float]:
        xc, yc, vs, vh, xh, q, g = x[0:3], x[3:6], x[6:9], x[9:12], x[12:15], x[15:18], x[18:21]
        m1, m0 = x[21], x[22]
        ws = [w[i] + al * yc[i] + be * xc[i] for i in r3]
        a = [ff[i] - g[i] for i in r3]
        a_s = [ff[i] - vs[i] for i in r3]
        fh = [(Ka * a[i] + Kvc * q[i] + Kac * (a_s[i] + vh[i])) / (1 + Kac) for i in r3]
        whs = [(xh[i] + Kw * w[i] + Kwc * ws[i]) / (1 + Kwc) for i in r3]
        wh = [Kw * w[i] + Kwc * (ws[i] - whs[i]) for i in r3]
        dv = [vs[i] - vh[i] for i in r3]
        u = (dv[0] ** 2 + dv[1] ** 2 + dv[2] ** 2) / b2
        H = u / (1 + u)
        c1, c2, c3 = _cross(ws, vs), _cross(whs, vh), _cross(w, g)
        return (
            list(yc)
            + [-al * yc[i] - be * xc[i] - w[i] for i in r3]
            + [(ff[i] - vs[i]) / tau - c1[i] for i in r3]
            + [(fh[i] - vh[i]) / tau - c2[i] for i in r3]
            + [-(xh[i] + wh[i]) / td for i in r3]
            + dv
            + [-c for c in c3]
            + [(P * H - m0 - 2 * tI * m1) / tI**2, m1]
        )

    return rhs


def make_misc_rhs(p: dict[str, float]) -> Rhs:
    """dx/dt of the 22 MISC states x_scc, v_s, v̂_s, x̂_scc, x_vc, g, u_f, u̇_f, u_s, u̇_s (svc-misc.md,
    x_vc = ∫Δv) for input ω, f; parameters ``p`` by the spec's names (K_a, K_w, K_wc, K_ac, K_vc, tau_d,
    tau, b, beta1, beta2, K)."""
    r = range(3)

    def rhs(x: list[float], w: list[float], f: list[float]) -> list[float]:
        xs, vs, vh, xh, xvc, g = x[0:3], x[3:6], x[6:9], x[9:12], x[12:15], x[15:18]
        uf, duf, us, dus = x[18], x[19], x[20], x[21]
        a = [f[i] - g[i] for i in r]
        ws = [xs[i] + w[i] for i in r]
        a_s = [f[i] - vs[i] for i in r]
        fh = [
            (p["K_a"] * a[i] + p["K_vc"] * xvc[i] + p["K_ac"] * (a_s[i] + vh[i])) / (1 + p["K_ac"]) for i in r
        ]
        whs = [(xh[i] + p["K_w"] * w[i] + p["K_wc"] * ws[i]) / (1 + p["K_wc"]) for i in r]
        c = math.sqrt(sum((vs[i] - vh[i]) ** 2 for i in r))
        H = (c / p["b"]) ** 2 / (1 + (c / p["b"]) ** 2)
        c1, c2, c3 = _cross(ws, vs), _cross(whs, vh), _cross(w, g)
        b1, b2 = p["beta1"], p["beta2"]
        return (
            [-(xs[i] + w[i]) / p["tau_d"] for i in r]
            + [(f[i] - vs[i]) / p["tau"] - c1[i] for i in r]
            + [(fh[i] - vh[i]) / p["tau"] - c2[i] for i in r]
            + [-(xh[i] + p["K_w"] * w[i] + p["K_wc"] * (ws[i] - whs[i])) / p["tau_d"] for i in r]
            + [vs[i] - vh[i] for i in r]
            + [-c3[i] for i in r]
            + [duf, (p["K"] * H * us - uf - 2 * b1 * duf) / b1**2, dus, (H - us - 2 * b2 * dus) / b2**2]
        )

    return rhs


def rest_state(g0: np.ndarray, name: str) -> np.ndarray:
    """The rest equilibrium for gravity g0 in head axes: v_s = v̂_s = g = g0, q = g0/K_vc, rest 0."""
    x = np.zeros(23)
    x[6:9] = x[9:12] = x[18:21] = g0
    x[15:18] = np.asarray(g0) / PARAMETER_SETS[name].K_vc
    return x


def _linear(rhs: Rhs, t0: float, h: float, w: tuple, f: tuple):  # type: ignore[no-untyped-def]
    """The right-hand side on one interval with the input linear in time from its two end values."""
    (w0, dw), (f0, df) = w, f

    def fun(tt: float, y: np.ndarray) -> list[float]:
        s = (tt - t0) / h
        return rhs(y.tolist(), [w0[i] + dw[i] * s for i in range(3)], [f0[i] + df[i] * s for i in range(3)])

    return fun


def _interval(rhs: Rhs, x: np.ndarray, t0: float, t1: float, wa, wb, fa, fb) -> np.ndarray:  # type: ignore[no-untyped-def]
    h = t1 - t0
    dw = [wb[i] - wa[i] for i in range(3)]
    df = [fb[i] - fa[i] for i in range(3)]
    sol = DOP853(_linear(rhs, t0, h, (wa, dw), (fa, df)), t0, x, t1, rtol=1e-10, atol=1e-12, first_step=h)
    while sol.status == "running":
        sol.step()
    assert sol.status == "finished"
    return np.asarray(sol.y)


def reference(
    t: np.ndarray, omega: np.ndarray, f: np.ndarray, name: str, g0: np.ndarray | None = None
) -> np.ndarray:
    """States (n, 23) at the samples, started at the rest equilibrium of ``g0`` (default ``f[0]``)."""
    rhs = make_rhs(name)
    x = rest_state(np.asarray(f[0] if g0 is None else g0, dtype=float), name)
    out = np.empty((t.size, 23))
    out[0] = x
    om, fl = omega.tolist(), f.tolist()
    for k in range(t.size - 1):
        x = _interval(rhs, x, float(t[k]), float(t[k + 1]), om[k], om[k + 1], fl[k], fl[k + 1])
        out[k + 1] = x
    return out


def reference_exposure(
    t: np.ndarray,
    omega: np.ndarray,
    f: np.ndarray,
    name: str,
    *,
    g0: np.ndarray,
    rest_f: np.ndarray,
    rest_s: float,
) -> tuple[float, float]:
    """(MSI at t[-1], largest MSI over motion and rest) of an exposure with physical boundaries: start
    at the rest equilibrium of ``g0``; after the motion, one sample step to (ω = 0, ``rest_f``), then
    ``rest_s`` in total of rest at that input."""
    rhs = make_rhs(name)
    states = reference(t, omega, f, name, g0=g0)
    end = float(states[-1, 22])
    h = float(t[1] - t[0])
    x = _interval(rhs, states[-1], 0.0, h, omega[-1].tolist(), [0.0] * 3, f[-1].tolist(), list(rest_f))
    peak = max(float(np.max(states[:, 22])), float(x[22]))
    fr = list(rest_f)

    def at_rest(_t: float, y: np.ndarray) -> list[float]:
        return rhs(y.tolist(), [0.0, 0.0, 0.0], fr)

    def d_msi(_t: float, y: np.ndarray) -> float:
        return float(y[21])

    d_msi.direction = -1  # type: ignore[attr-defined]
    sol = solve_ivp(at_rest, (h, rest_s), x, method="DOP853", rtol=1e-11, atol=1e-13, events=d_msi)
    assert sol.status == 0
    candidates = [float(sol.y[22, -1]), *(float(y[22]) for y in sol.y_events[0])]
    return end, max(peak, *candidates)
