"""Compiled (numba) kernel of the true-gravity state of the SVC model on its own. Private: use
:func:`msdata.svc.transport_gravity`.

The model's true gravity in head axes follows dg/dt = −ω × g (state 18–20 of ``_kernels``); this kernel
integrates exactly that, with the integrator of ``_kernels.run_series`` (RK4, ω interpolated linearly
between samples, |g| renormalised after each step), so that a specific force built as ``g + a`` from its
output is what the model's own g state sees.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from msdata.svc import _jit  # noqa: F401  (sets the numba cache folder before any kernel is defined)


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _cross_rhs(wx, wy, wz, gx, gy, gz, d):
    # dg/dt = −ω × g
    d[0] = -(wy * gz - wz * gy)
    d[1] = -(wz * gx - wx * gz)
    d[2] = -(wx * gy - wy * gx)


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def transport(omega, g0, dt, out):
    """g at every sample of ``omega`` (n, 3) from ``g0`` at the first, into ``out`` (n, 3)."""
    n = omega.shape[0]
    g = np.empty(3)
    g[0] = g0[0]
    g[1] = g0[1]
    g[2] = g0[2]
    norm = math.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
    k1 = np.empty(3)
    k2 = np.empty(3)
    k3 = np.empty(3)
    k4 = np.empty(3)
    xt = np.empty(3)
    h2 = 0.5 * dt
    h6 = dt / 6.0
    for k in range(n):
        out[k, 0] = g[0]
        out[k, 1] = g[1]
        out[k, 2] = g[2]
        if k == n - 1:
            break
        w0x, w0y, w0z = omega[k, 0], omega[k, 1], omega[k, 2]
        w1x, w1y, w1z = omega[k + 1, 0], omega[k + 1, 1], omega[k + 1, 2]
        wmx, wmy, wmz = 0.5 * (w0x + w1x), 0.5 * (w0y + w1y), 0.5 * (w0z + w1z)
        _cross_rhs(w0x, w0y, w0z, g[0], g[1], g[2], k1)
        for i in range(3):
            xt[i] = g[i] + h2 * k1[i]
        _cross_rhs(wmx, wmy, wmz, xt[0], xt[1], xt[2], k2)
        for i in range(3):
            xt[i] = g[i] + h2 * k2[i]
        _cross_rhs(wmx, wmy, wmz, xt[0], xt[1], xt[2], k3)
        for i in range(3):
            xt[i] = g[i] + dt * k3[i]
        _cross_rhs(w1x, w1y, w1z, xt[0], xt[1], xt[2], k4)
        for i in range(3):
            g[i] += h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
        m = math.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
        if m != norm and m > 0.0:  # as _kernels._renorm_g: skipped when exact, so a rest stays exact
            for i in range(3):
                g[i] *= norm / m
