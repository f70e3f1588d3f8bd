"""Compiled (numba) continuation of the SVC model at rest. Private: use :func:`msdata.svc.simulate_exposure`.

After the motion the head is still (ω = 0) and the specific force is constant (gravity in head axes at
the final head orientation). The state then relaxes slowly (time constants 2–720 s), so the rest is
integrated at a coarse step: one step from the last motion sample to the first rest input (input linear
in time over that step, as during the motion), then constant-input steps of ``dt``. The state layout and
the right-hand side are those of :mod:`msdata.svc._kernels`.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from msdata.svc._kernels import NSTATE, _renorm_g, _rhs, constants


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _rk4_step(x, w0, f0, w1, f1, h, c, k1, k2, k3, k4, xt, o):
    """One classical RK4 step of length ``h`` with the input linear from (w0, f0) to (w1, f1)."""
    wm0 = 0.5 * (w0[0] + w1[0])
    wm1 = 0.5 * (w0[1] + w1[1])
    wm2 = 0.5 * (w0[2] + w1[2])
    fm0 = 0.5 * (f0[0] + f1[0])
    fm1 = 0.5 * (f0[1] + f1[1])
    fm2 = 0.5 * (f0[2] + f1[2])
    _rhs(x, w0[0], w0[1], w0[2], f0[0], f0[1], f0[2], c, k1, o, False)
    for i in range(NSTATE):
        xt[i] = x[i] + 0.5 * h * k1[i]
    _rhs(xt, wm0, wm1, wm2, fm0, fm1, fm2, c, k2, o, False)
    for i in range(NSTATE):
        xt[i] = x[i] + 0.5 * h * k2[i]
    _rhs(xt, wm0, wm1, wm2, fm0, fm1, fm2, c, k3, o, False)
    for i in range(NSTATE):
        xt[i] = x[i] + h * k3[i]
    _rhs(xt, w1[0], w1[1], w1[2], f1[0], f1[1], f1[2], c, k4, o, False)
    for i in range(NSTATE):
        x[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def rest(x0, w_last, f_last, f_rest, dt_first, dt, p, method, msi):
    """Continue from state ``x0`` (the state at the last motion sample, input ``w_last``, ``f_last``).

    The first step (``dt_first``, the motion's sample step) takes the input from (w_last, f_last) to
    (0, f_rest); the following ``msi.size − 1`` steps of ``dt`` hold (0, f_rest). ``method`` 0 = forward
    Euler (input held over each step, as the author's scheme), 1 = RK4. ``msi[k]`` is the MSI after
    step k + 1. Returns the final state.
    """
    c = constants(p)
    x = x0.copy()
    g_norm = math.sqrt(x[18] * x[18] + x[19] * x[19] + x[20] * x[20])
    zero = np.zeros(3)
    k1 = np.empty(NSTATE)
    k2 = np.empty(NSTATE)
    k3 = np.empty(NSTATE)
    k4 = np.empty(NSTATE)
    xt = np.empty(NSTATE)
    o = np.empty(11)
    for k in range(msi.size):
        h = dt_first if k == 0 else dt
        w0 = w_last if k == 0 else zero
        f0 = f_last if k == 0 else f_rest
        if method == 0:
            _rhs(x, w0[0], w0[1], w0[2], f0[0], f0[1], f0[2], c, k1, o, False)
            for i in range(NSTATE):
                x[i] += h * k1[i]
        else:
            _rk4_step(x, w0, f0, zero, f_rest, h, c, k1, k2, k3, k4, xt, o)
        _renorm_g(x, g_norm)
        msi[k] = x[22]
    return x
