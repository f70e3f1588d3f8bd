"""Compiled kernels of the MISC fit's fast path. Private: use :func:`msdata.svc.fit`.

The conflict |Δv| of the MISC structure does not depend on the symptom stage (b, K, β₁, β₂ enter only
after it: H = (c/b)²/(1 + (c/b)²), then the two second-order paths), so a fit of those four runs the
sensory model once per exposure, keeping |Δv|² at every integration stage of every step
(:func:`stage_conflicts`, the integrator of ``_kernels.run_series`` with the same arithmetic), and each
evaluation redoes only the 4-state symptom stage with the scheme's own steps
(:func:`misc_from_stages`). Because the sensory states never see the symptom states, the stage values of
H are exactly those of a full run, and so are the outputs (up to rounding, ~1e-15 relative).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba import prange

from msdata.svc import _kernels, _kernels_misc

_rhs = _kernels._rhs
_layout = _kernels._layout
_renorm_g = _kernels._renorm_g
UF = _kernels_misc.UF


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _dv2(x, vsi, vhi):
    """|Δv|² = |v_s − v̂_s|² of a state, summed as the right-hand side sums it."""
    dvx = x[vsi] - x[vhi]
    dvy = x[vsi + 1] - x[vhi + 1]
    dvz = x[vsi + 2] - x[vhi + 2]
    return dvx * dvx + dvy * dvy + dvz * dvz


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def stage_conflicts(omega, f, dt, c, x0, method, out):
    """Integrate from state ``x0`` over the samples exactly as ``_kernels.run_series`` and write |Δv|² at
    every stage of every step: ``out[k, j]`` for step k (t_k → t_k+1) and stage j (Euler: j = 0, the
    state at t_k; RK4: j = 0…3, the stage states x, x + h/2·k1, x + h/2·k2, x + h·k3). Any structure
    (selected by the type of ``c``). Returns the state at the last sample."""
    ns, gi, vsi, vhi = _layout(c)
    n = omega.shape[0]
    x = x0.copy()
    g_norm = math.sqrt(x[gi] * x[gi] + x[gi + 1] * x[gi + 1] + x[gi + 2] * x[gi + 2])
    k1 = np.empty(ns)
    k2 = np.empty(ns)
    k3 = np.empty(ns)
    k4 = np.empty(ns)
    xt = np.empty(ns)
    o = np.empty(11)
    h = dt
    h2 = 0.5 * dt
    h6 = dt / 6.0
    for k in range(n - 1):
        w0x = omega[k, 0]
        w0y = omega[k, 1]
        w0z = omega[k, 2]
        f0x = f[k, 0]
        f0y = f[k, 1]
        f0z = f[k, 2]
        _rhs(c, x, w0x, w0y, w0z, f0x, f0y, f0z, k1, o, False)
        out[k, 0] = _dv2(x, vsi, vhi)
        if method == 0:
            for i in range(ns):
                x[i] += h * k1[i]
        else:
            w1x = omega[k + 1, 0]
            w1y = omega[k + 1, 1]
            w1z = omega[k + 1, 2]
            f1x = f[k + 1, 0]
            f1y = f[k + 1, 1]
            f1z = f[k + 1, 2]
            wmx = 0.5 * (w0x + w1x)
            wmy = 0.5 * (w0y + w1y)
            wmz = 0.5 * (w0z + w1z)
            fmx = 0.5 * (f0x + f1x)
            fmy = 0.5 * (f0y + f1y)
            fmz = 0.5 * (f0z + f1z)
            for i in range(ns):
                xt[i] = x[i] + h2 * k1[i]
            out[k, 1] = _dv2(xt, vsi, vhi)
            _rhs(c, xt, wmx, wmy, wmz, fmx, fmy, fmz, k2, o, False)
            for i in range(ns):
                xt[i] = x[i] + h2 * k2[i]
            out[k, 2] = _dv2(xt, vsi, vhi)
            _rhs(c, xt, wmx, wmy, wmz, fmx, fmy, fmz, k3, o, False)
            for i in range(ns):
                xt[i] = x[i] + h * k3[i]
            out[k, 3] = _dv2(xt, vsi, vhi)
            _rhs(c, xt, w1x, w1y, w1z, f1x, f1y, f1z, k4, o, False)
            for i in range(ns):
                x[i] += h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
        _renorm_g(x, gi, g_norm)
    return x


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _symptom(uf, vf, us, vs, inv_b2, K, ib1, tb1, ib2, tb2, s):
    """The symptom stage of ``_kernels_misc.rhs`` for the stage conflict ``s`` = |Δv|²: the derivatives
    of (u_f, u̇_f, u_s, u̇_s), same arithmetic."""
    q = s * inv_b2
    H = q / (1.0 + q)
    return vf, (K * H * us - uf - tb1 * vf) * ib1, vs, (H - us - tb2 * vs) * ib2


QUIET_Q = 1e-10
"""Below this q = |Δv|²/b² (H ≈ q), for every later stage of an exposure, the symptom stage is taken as
unforced (H = 0): from there each step of the scheme is a fixed 2 × 2 matrix per path, and the gap to the
next observation is jumped over with matrix powers. The input left out is < 1e-16 per second; for the
rest after a drive, whose conflict decays within a minute, this skips almost every rest step."""


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _step_matrix(beta, h, rk4):
    """The scheme's step (u, u̇) → (u, u̇) on the unforced path β² ü + 2β u̇ + u = 0: for RK4
    I + hA + (hA)²/2 + (hA)³/6 + (hA)⁴/24, for Euler I + hA, A = [[0, 1], [−1/β², −2/β]]."""
    a10 = -1.0 / (beta * beta)
    a11 = -2.0 / beta
    # M = hA
    m00 = 0.0
    m01 = h
    m10 = h * a10
    m11 = h * a11
    r00 = 1.0 + m00
    r01 = m01
    r10 = m10
    r11 = 1.0 + m11
    if rk4:
        p00, p01, p10, p11 = m00, m01, m10, m11
        fac = 1.0
        for n in range(2, 5):
            fac *= n
            q00 = p00 * m00 + p01 * m10
            q01 = p00 * m01 + p01 * m11
            q10 = p10 * m00 + p11 * m10
            q11 = p10 * m01 + p11 * m11
            p00, p01, p10, p11 = q00, q01, q10, q11
            r00 += p00 / fac
            r01 += p01 / fac
            r10 += p10 / fac
            r11 += p11 / fac
    return r00, r01, r10, r11


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _power_apply(m00, m01, m10, m11, n, u, v):
    """(u, v) after n steps of the matrix M: Mⁿ·(u, v) by binary powers."""
    while n > 0:
        if n & 1:
            u, v = m00 * u + m01 * v, m10 * u + m11 * v
        n >>= 1
        if n:
            m00, m01, m10, m11 = (
                m00 * m00 + m01 * m10,
                m00 * m01 + m01 * m11,
                m10 * m00 + m11 * m10,
                m10 * m01 + m11 * m11,
            )
    return u, v


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _quiet_from(smax, base, nsteps, uniform_from, inv_b2):
    """First step from which the exposure is unforced (every later stage has q < QUIET_Q) and the step
    size constant (``uniform_from``): binary search on the non-increasing ``smax``."""
    lo = 0
    hi = nsteps
    limit = QUIET_Q / inv_b2
    while lo < hi:
        mid = (lo + hi) // 2
        if smax[base + mid] < limit:
            hi = mid
        else:
            lo = mid + 1
    return max(lo, uniform_from)


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _misc_series(stages, h, smax, base, nsteps, uniform_from, b, K, beta1, beta2, obs_step, j0, j1, out_row):
    """One row of parameters on one exposure (see :func:`misc_from_stages`)."""
    nst = stages.shape[1]
    inv_b2 = 1.0 / (b * b)
    ib1 = 1.0 / (beta1 * beta1)
    tb1 = 2.0 * beta1
    ib2 = 1.0 / (beta2 * beta2)
    tb2 = 2.0 * beta2
    kq = _quiet_from(smax, base, nsteps, uniform_from, inv_b2)
    uf = 0.0
    vf = 0.0
    us = 0.0
    vs = 0.0
    k = 0
    for jj in range(j0, j1):
        target = obs_step[jj]
        stop = min(target, kq)
        while k < stop:
            row = base + k
            hk = h[row]
            a0, a1, a2, a3 = _symptom(uf, vf, us, vs, inv_b2, K, ib1, tb1, ib2, tb2, stages[row, 0])
            if nst == 1:
                uf += hk * a0
                vf += hk * a1
                us += hk * a2
                vs += hk * a3
                k += 1
                continue
            h2 = 0.5 * hk
            h6 = hk / 6.0
            b0, b1, b2, b3 = _symptom(
                uf + h2 * a0, vf + h2 * a1, us + h2 * a2, vs + h2 * a3, inv_b2, K, ib1, tb1, ib2, tb2,
                stages[row, 1],
            )  # fmt: skip
            c0, c1, c2, c3 = _symptom(
                uf + h2 * b0, vf + h2 * b1, us + h2 * b2, vs + h2 * b3, inv_b2, K, ib1, tb1, ib2, tb2,
                stages[row, 2],
            )  # fmt: skip
            d0, d1, d2, d3 = _symptom(
                uf + hk * c0, vf + hk * c1, us + hk * c2, vs + hk * c3, inv_b2, K, ib1, tb1, ib2, tb2,
                stages[row, 3],
            )  # fmt: skip
            uf += h6 * (a0 + 2.0 * (b0 + c0) + d0)
            vf += h6 * (a1 + 2.0 * (b1 + c1) + d1)
            us += h6 * (a2 + 2.0 * (b2 + c2) + d2)
            vs += h6 * (a3 + 2.0 * (b3 + c3) + d3)
            k += 1
        if k < target:
            # unforced from kq on, one step size: jump to the observation
            hq = h[base + k]
            f00, f01, f10, f11 = _step_matrix(beta1, hq, nst == 4)
            s00, s01, s10, s11 = _step_matrix(beta2, hq, nst == 4)
            uf, vf = _power_apply(f00, f01, f10, f11, target - k, uf, vf)
            us, vs = _power_apply(s00, s01, s10, s11, target - k, us, vs)
            k = target
        out_row[jj] = uf + us


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def misc_from_stages(stages, h, smax, starts, uniform_from, rows, obs_start, obs_step, out):
    """MISC = u_f + u_s at the observation steps for every row of symptom parameters on every exposure.

    ``stages`` (N, nst): the stage conflicts of all exposures one after the other (:func:`stage_conflicts`;
    nst = 1 Euler, 4 RK4), ``h`` (N,) the step of each, ``smax`` (N,) the largest stage conflict from each
    step to the end of its exposure, ``starts`` (m + 1,) where each exposure's steps begin,
    ``uniform_from`` (m,) the step of each exposure from which the step size stays constant. ``rows``
    (r, 4): b [m/s²], K, β₁ [s], β₂ [s]. ``obs_start`` (m + 1,) and ``obs_step`` (k,): the observations of
    exposure e are ``obs_step[obs_start[e]:obs_start[e + 1]]``, sorted, each the number of steps after which
    the output is read (0 = the initial rest state). Writes ``out[row, obs]``. One thread;
    :func:`misc_from_stages_parallel` is the same over threads.
    """
    m = starts.shape[0] - 1
    for i in range(rows.shape[0]):
        for e in range(m):
            _misc_series(
                stages, h, smax, starts[e], starts[e + 1] - starts[e], uniform_from[e], rows[i, 0],
                rows[i, 1], rows[i, 2], rows[i, 3], obs_step, obs_start[e], obs_start[e + 1], out[i],
            )  # fmt: skip


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def misc_from_stages_parallel(stages, h, smax, starts, uniform_from, rows, obs_start, obs_step, out):
    """:func:`misc_from_stages` in parallel over (row, exposure)."""
    m = starts.shape[0] - 1
    r = rows.shape[0]
    for task in prange(r * m):
        i = task // m
        e = task - i * m
        _misc_series(
            stages, h, smax, starts[e], starts[e + 1] - starts[e], uniform_from[e], rows[i, 0], rows[i, 1],
            rows[i, 2], rows[i, 3], obs_step, obs_start[e], obs_start[e + 1], out[i],
        )  # fmt: skip
