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


QUIET_Q = 1e-10
"""Below this q = |Δv|²/b² (H ≈ q) for every later stage of an exposure, the symptom stage is taken as
unforced (H = 0): from there each step of the scheme is a fixed 2 × 2 matrix per path, and the gap to the
next observation is jumped over with matrix powers. The input left out is H < 1e-10 (its effect on MISC
below 1e-10); for the rest after a drive, whose conflict decays within minutes, it skips most rest
steps."""


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _path(u, v, w, ib, tb):
    """One path of the symptom stage, β² ü + 2β u̇ + u = w, as ``_kernels_misc.rhs`` writes it:
    (u̇, (w − u − 2β u̇)/β²) with ``ib`` = 1/β², ``tb`` = 2β."""
    return v, (w - u - tb * v) * ib


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def path_step(h, beta, rk4):
    """The scheme's step on one symptom path as a linear map (the scheme applied to unit states and unit
    stage inputs, as ``_kernels.lag_recursion`` does for the MSI lag):
    (u, u̇)⁺ = Φ·(u, u̇) + Σ_j G[:, j]·w_j, and the path's value at stage j, u_j = P[j]·(u, u̇) +
    Σ_i Q[j, i]·w_i (the stage states RK4 evaluates the derivative at; Euler: one stage, the state).
    Returns Φ (2, 2), G (2, 4), P (4, 2), Q (4, 4) (stages and inputs past the first are 0 for Euler)."""
    ib = 1.0 / (beta * beta)
    tb = 2.0 * beta
    phi = np.zeros((2, 2))
    G = np.zeros((2, 4))
    P = np.zeros((4, 2))
    Q = np.zeros((4, 4))
    su = np.zeros(4)
    w = np.zeros(4)
    for case in range(6):
        u = 1.0 if case == 0 else 0.0
        v = 1.0 if case == 1 else 0.0
        w[:] = 0.0
        su[:] = 0.0
        if case >= 2:
            w[case - 2] = 1.0
        su[0] = u
        a0, a1 = _path(u, v, w[0], ib, tb)
        if rk4:
            h2 = 0.5 * h
            x0 = u + h2 * a0
            x1 = v + h2 * a1
            su[1] = x0
            b0, b1 = _path(x0, x1, w[1], ib, tb)
            x0 = u + h2 * b0
            x1 = v + h2 * b1
            su[2] = x0
            c0, c1 = _path(x0, x1, w[2], ib, tb)
            x0 = u + h * c0
            x1 = v + h * c1
            su[3] = x0
            d0, d1 = _path(x0, x1, w[3], ib, tb)
            un = u + h / 6.0 * (a0 + 2.0 * (b0 + c0) + d0)
            vn = v + h / 6.0 * (a1 + 2.0 * (b1 + c1) + d1)
        else:
            un = u + h * a0
            vn = v + h * a1
        if case < 2:
            phi[0, case] = un
            phi[1, case] = vn
            for j in range(4):
                P[j, case] = su[j]
        else:
            G[0, case - 2] = un
            G[1, case - 2] = vn
            for j in range(4):
                Q[j, case - 2] = su[j]
    return phi, G, P, Q


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _hill(s, inv_b2):
    """H = q/(1 + q), q = |Δv|²/b², as the right-hand side computes it."""
    q = s * inv_b2
    return q / (1.0 + q)


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _power_apply(phi, n, u, v):
    """(u, v) after n unforced steps: Φⁿ·(u, v) by binary powers."""
    m00 = phi[0, 0]
    m01 = phi[0, 1]
    m10 = phi[1, 0]
    m11 = phi[1, 1]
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
def _advance(stages, base, k0, k1, inv_b2, K, p1, g1, p2, g2, P, Q, uf, vf, us, vs):
    """Steps k0…k1−1 of one exposure at one step size (its maps :func:`path_step` for β₁: ``p1``, ``g1``;
    for β₂: ``p2``, ``g2``, ``P``, ``Q``), from the state (u_f, u̇_f, u_s, u̇_s)."""
    f00 = p1[0, 0]
    f01 = p1[0, 1]
    f10 = p1[1, 0]
    f11 = p1[1, 1]
    s00 = p2[0, 0]
    s01 = p2[0, 1]
    s10 = p2[1, 0]
    s11 = p2[1, 1]
    if stages.shape[1] == 1:
        a0 = g1[0, 0]
        a1 = g1[1, 0]
        c0 = g2[0, 0]
        c1 = g2[1, 0]
        for k in range(k0, k1):
            H0 = _hill(stages[base + k, 0], inv_b2)
            w0 = K * H0 * us
            ns = s00 * us + s01 * vs + c0 * H0
            nv = s10 * us + s11 * vs + c1 * H0
            nf = f00 * uf + f01 * vf + a0 * w0
            vf = f10 * uf + f11 * vf + a1 * w0
            us = ns
            vs = nv
            uf = nf
        return uf, vf, us, vs
    a00, a01, a02, a03 = g1[0, 0], g1[0, 1], g1[0, 2], g1[0, 3]
    a10, a11, a12, a13 = g1[1, 0], g1[1, 1], g1[1, 2], g1[1, 3]
    c00, c01, c02, c03 = g2[0, 0], g2[0, 1], g2[0, 2], g2[0, 3]
    c10, c11, c12, c13 = g2[1, 0], g2[1, 1], g2[1, 2], g2[1, 3]
    p10, p11, q10 = P[1, 0], P[1, 1], Q[1, 0]
    p20, p21, q20, q21 = P[2, 0], P[2, 1], Q[2, 0], Q[2, 1]
    p30, p31, q30, q31, q32 = P[3, 0], P[3, 1], Q[3, 0], Q[3, 1], Q[3, 2]
    for k in range(k0, k1):
        row = base + k
        H0 = _hill(stages[row, 0], inv_b2)
        H1 = _hill(stages[row, 1], inv_b2)
        H2 = _hill(stages[row, 2], inv_b2)
        H3 = _hill(stages[row, 3], inv_b2)
        u1 = p10 * us + p11 * vs + q10 * H0
        u2 = p20 * us + p21 * vs + (q20 * H0 + q21 * H1)
        u3 = p30 * us + p31 * vs + (q30 * H0 + q31 * H1 + q32 * H2)
        w0 = K * H0 * us
        w1 = K * H1 * u1
        w2 = K * H2 * u2
        w3 = K * H3 * u3
        ns = s00 * us + s01 * vs + (c00 * H0 + c01 * H1 + c02 * H2 + c03 * H3)
        nv = s10 * us + s11 * vs + (c10 * H0 + c11 * H1 + c12 * H2 + c13 * H3)
        nf = f00 * uf + f01 * vf + (a00 * w0 + a01 * w1 + a02 * w2 + a03 * w3)
        vf = f10 * uf + f11 * vf + (a10 * w0 + a11 * w1 + a12 * w2 + a13 * w3)
        us = ns
        vs = nv
        uf = nf
    return uf, vf, us, vs


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _misc_series(stages, h, smax, base, nsteps, uniform_from, b, K, beta1, beta2, obs_step, j0, j1, out_row):
    """One row of parameters on one exposure (see :func:`misc_from_stages`).

    Each step of the scheme on the symptom stage is linear in its state given the stage values of H
    and of K·H·u_s (the slow path does not see the fast one), so a step is two 2 × 2 maps with input
    terms (:func:`path_step`): the same numbers as stepping the four states (to rounding, ~1e-13 over
    10⁵ steps), with a shorter dependency chain. The step size changes at most twice in an exposure
    (motion, the step to rest, the rest): each stretch of one size is one :func:`_advance`."""
    rk4 = stages.shape[1] == 4
    inv_b2 = 1.0 / (b * b)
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
            hk = h[base + k]
            end = k + 1
            while end < stop and h[base + end] == hk:
                end += 1
            p1, g1, _, _ = path_step(hk, beta1, rk4)
            p2, g2, P, Q = path_step(hk, beta2, rk4)
            uf, vf, us, vs = _advance(stages, base, k, end, inv_b2, K, p1, g1, p2, g2, P, Q, uf, vf, us, vs)
            k = end
        if k < target:
            # unforced from kq on, one step size: jump to the observation
            p1, _, _, _ = path_step(h[base + k], beta1, rk4)
            p2, _, _, _ = path_step(h[base + k], beta2, rk4)
            uf, vf = _power_apply(p1, target - k, uf, vf)
            us, vs = _power_apply(p2, target - k, us, vs)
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
