"""Compiled (numba) rest continuation of the SVC model: the model at a constant input (ω = 0, f held),
integrated by the Dormand–Prince 5(4) pair with step-size control and read on a uniform output grid
through the pair's dense output. Private: use :func:`msdata.svc.simulate_exposure`.

Why: after an exposure the model goes on at rest for minutes (the MSI lag has τ_I = 720 s). The input is
constant, the solution smooth, and its fast part (the lightly damped sensory modes, periods of 5–9 s)
dies out within a few minutes, so a step that adapts to what is left does in a few thousand right-hand
side evaluations what fixed RK4 steps of 0.05 s do in 120 000.

Error control. What the output depends on is the *deviation* of the state from the rest equilibrium of
the held input (canal states 0, v_s = v̂_s = f, ĝ = f − K_a·(f − g), g as it is), which may be tiny next to
the states themselves (v_s ≈ 9.81 m/s²). Each state's local error is therefore measured against its own
deviation (the sickness states against their own size) plus :data:`FLOOR` times the largest deviation
its block (canal, sensory, sickness) has had so far; the step is accepted when every ratio, over
``rtol``, is ≤ 1. The measure scales with the deviation, and so does the error of a step sequence
chosen by it (the model is close to linear in small deviations): the output's *relative* accuracy does
not depend on the size of the exposure. The true gravity g is constant at ω = 0 (its derivative is
exactly 0) and takes no part.

Coefficients: Dormand & Prince (1980), J. Comput. Appl. Math. 6:19–26, with Shampine's (1986)
quartic dense output, Math. Comp. 46:135–150 (as in SciPy's ``RK45``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from msdata.svc import _kernels_misc  # noqa: F401  (registers the MISC structure with the integrator)
from msdata.svc._kernels import _layout, _output, _rhs

FLOOR = 1e-2
"""Share of a block's largest deviation so far that every state of the block may err by (× rtol)."""

# Dormand–Prince 5(4): nodes, stage weights, 5th-order weights, error weights (5th − 4th order)
C2, C3, C4, C5 = 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0
A21 = 1.0 / 5.0
A31, A32 = 3.0 / 40.0, 9.0 / 40.0
A41, A42, A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
A51, A52, A53, A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
A61, A62, A63, A64, A65 = 9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0
B1, B3, B4, B5, B6 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
E1, E3, E4, E5, E6, E7 = (
    -71.0 / 57600.0, 71.0 / 16695.0, -71.0 / 1920.0, 17253.0 / 339200.0, -22.0 / 525.0, 1.0 / 40.0
)  # fmt: skip
# dense output: y(s + θh) = y(s) + h·Σ_i k_i·(P[i,0]θ + P[i,1]θ² + P[i,2]θ³ + P[i,3]θ⁴) (row 1 is 0)
P = np.array(
    [
        [1.0, -8048581381.0 / 2820520608.0, 8663915743.0 / 2820520608.0, -12715105075.0 / 11282082432.0],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 131558114200.0 / 32700410799.0, -68118460800.0 / 10900136933.0, 87487479700.0 / 32700410799.0],
        [0.0, -1754552775.0 / 470086768.0, 14199869525.0 / 1410260304.0, -10690763975.0 / 1880347072.0],
        [
            0.0,
            127303824393.0 / 49829197408.0,
            -318862633887.0 / 49829197408.0,
            701980252875.0 / 199316789632.0,
        ],
        [0.0, -282668133.0 / 205662961.0, 2019193451.0 / 616988883.0, -1453857185.0 / 822651844.0],
        [0.0, 40617522.0 / 29380423.0, -110615467.0 / 29380423.0, 69997945.0 / 29380423.0],
    ]
)


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _equilibrium(c, x, fx, fy, fz):
    """The rest equilibrium of the held input f for state ``x`` (its g kept), and the error block of
    each state (0 canal, 1 sensory, 2 sickness, −1 the true gravity, which does not move)."""
    ns, gi, vs, _ = _layout(c)
    xe = np.zeros(ns)
    block = np.zeros(ns, dtype=np.int64)
    for i in range(vs + 6, vs + 9):  # internal canal state: canal block
        block[i] = 0
    f3 = (fx, fy, fz)
    for j in range(3):
        xe[vs + j] = f3[j]
        xe[vs + 3 + j] = f3[j]
        xe[vs + 9 + j] = f3[j] - c.K_a * (f3[j] - x[gi + j])
        xe[gi + j] = x[gi + j]
        block[vs + j] = 1
        block[vs + 3 + j] = 1
        block[vs + 9 + j] = 1
        block[gi + j] = -1
    for i in range(gi + 3, ns):
        block[i] = 2
    return xe, block


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _error_ratio(x, xn, err, xe, block, zmax, zn, rtol):
    """Largest |local error| / (rtol·(deviation + FLOOR·block's largest deviation)); updates ``zn`` to
    the blocks' largest deviations including the new state."""
    for b in range(3):
        zn[b] = zmax[b]
    for i in range(x.shape[0]):
        b = block[i]
        if b >= 0:
            zn[b] = max(zn[b], abs(xn[i] - xe[i]))
    worst = 0.0
    for i in range(x.shape[0]):
        b = block[i]
        if b < 0 or err[i] == 0.0:
            continue
        scale = rtol * (max(abs(x[i] - xe[i]), abs(xn[i] - xe[i])) + FLOOR * zn[b])
        if scale > 0.0:  # 0: the block has not moved from its equilibrium at either end
            worst = max(worst, abs(err[i]) / scale)
    return worst


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _stages(c, x, h, fx, fy, fz, k, xs, xn, err, o):
    """One Dormand-Prince 5(4) step of size ``h`` from ``x`` (``k[0]`` its slope): the stages into ``k``,
    the 5th-order state into ``xn``, the error estimate into ``err``."""
    ns = x.shape[0]
    for i in range(ns):
        xs[i] = x[i] + h * A21 * k[0, i]
    _rhs(c, xs, 0.0, 0.0, 0.0, fx, fy, fz, k[1], o, False)
    for i in range(ns):
        xs[i] = x[i] + h * (A31 * k[0, i] + A32 * k[1, i])
    _rhs(c, xs, 0.0, 0.0, 0.0, fx, fy, fz, k[2], o, False)
    for i in range(ns):
        xs[i] = x[i] + h * (A41 * k[0, i] + A42 * k[1, i] + A43 * k[2, i])
    _rhs(c, xs, 0.0, 0.0, 0.0, fx, fy, fz, k[3], o, False)
    for i in range(ns):
        xs[i] = x[i] + h * (A51 * k[0, i] + A52 * k[1, i] + A53 * k[2, i] + A54 * k[3, i])
    _rhs(c, xs, 0.0, 0.0, 0.0, fx, fy, fz, k[4], o, False)
    for i in range(ns):
        xs[i] = x[i] + h * (A61 * k[0, i] + A62 * k[1, i] + A63 * k[2, i] + A64 * k[3, i] + A65 * k[4, i])
    _rhs(c, xs, 0.0, 0.0, 0.0, fx, fy, fz, k[5], o, False)
    for i in range(ns):
        xn[i] = x[i] + h * (B1 * k[0, i] + B3 * k[2, i] + B4 * k[3, i] + B5 * k[4, i] + B6 * k[5, i])
    _rhs(c, xn, 0.0, 0.0, 0.0, fx, fy, fz, k[6], o, False)
    for i in range(ns):
        err[i] = h * (E1 * k[0, i] + E3 * k[2, i] + E4 * k[3, i] + E5 * k[4, i] + E6 * k[5, i] + E7 * k[6, i])


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _emit(c, x, k, q, s, h, step, j, n, last, out):
    """The outputs at the grid times k·``step`` inside the accepted step [s, s + h] (all remaining ones
    when ``last``), from the output's quartic over the step; returns the next grid index."""
    y0 = _output(c, x)
    for m in range(4):  # the output's quartic over the step: y0 + h·θ(q0 + θ(q1 + θ(q2 + θ q3)))
        q[m] = 0.0
        for i in range(7):
            q[m] += _output(c, k[i]) * P[i, m]
    while j < n and (last or j * step <= s + h):
        th = min(1.0, (j * step - s) / h)
        out[j] = y0 + h * th * (q[0] + th * (q[1] + th * (q[2] + th * q[3])))
        j += 1
    return j


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def rest_adaptive(c, x0, fx, fy, fz, step, rtol, out):
    """The model from state ``x0`` at the constant input ω = 0, f = (fx, fy, fz), its output (MSI or
    MISC, by the structure of ``c``) at the times k·``step`` after x0's, k = 0…len(out) − 1, into
    ``out``. Returns (state at the last output time, accepted steps, rejected steps)."""
    ns = x0.shape[0]
    n = out.shape[0]
    x = x0.copy()
    xe, block = _equilibrium(c, x, fx, fy, fz)
    zmax = np.zeros(3)
    zn = np.zeros(3)
    for i in range(ns):
        if block[i] >= 0:
            zmax[block[i]] = max(zmax[block[i]], abs(x[i] - xe[i]))
    k = np.empty((7, ns))
    xs = np.empty(ns)
    xn = np.empty(ns)
    err = np.empty(ns)
    o = np.empty(11)
    q = np.empty(4)
    _rhs(c, x, 0.0, 0.0, 0.0, fx, fy, fz, k[0], o, False)
    out[0] = _output(c, x)
    end = step * (n - 1)
    s = 0.0
    h = step
    j = 1
    accepted = 0
    rejected = 0
    failed = False
    while j < n:
        last = s + h >= end - 1e-12 * end
        if last:
            h = end - s
        _stages(c, x, h, fx, fy, fz, k, xs, xn, err, o)
        ratio = _error_ratio(x, xn, err, xe, block, zmax, zn, rtol)
        if not math.isfinite(ratio):  # a non-finite state: no step size helps
            out[j:] = math.nan
            break
        if ratio > 1.0:
            rejected += 1
            h *= max(0.2, 0.9 * ratio**-0.2)
            failed = True
            continue
        j = _emit(c, x, k, q, s, h, step, j, n, last, out)
        s += h
        accepted += 1
        for i in range(ns):
            x[i] = xn[i]
            k[0, i] = k[6, i]
        for b in range(3):
            zmax[b] = zn[b]
        grow = 5.0 if ratio == 0.0 else min(5.0, max(0.2, 0.9 * ratio**-0.2))
        h *= min(1.0, grow) if failed else grow
        failed = False
    return x, accepted, rejected
