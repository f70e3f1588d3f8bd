"""Compiled (numba) integration kernels of the 6-DOF SVC model. Private: use :func:`msdata.svc.simulate`.

This module holds what the model structures share: the integrator (forward Euler and RK4 with the
input interpolated linearly, |g| renormalised after each step, batches over ``prange``, the converging
initialisation) and the sensory / internal-model part of the right-hand side (:func:`_sensory`); and
the MSI structure. The MISC structure is in ``_kernels_misc``. The integrator is generic over the
structure: :func:`register_structure` makes the type of the constants tuple ``c`` (:class:`MSIConstants`,
``_kernels_misc.MISCConstants``) select at compile time which right-hand side, output and state layout
are inlined (numba ``overload``), so each structure is compiled into its own specialisation with no
branch on the model in the loop.

State vector of the MSI structure (23 scalars, head axes x fwd / y left / z up):

====  ==========  =====================================================================
idx   name        meaning
====  ==========  =====================================================================
0-2   x_c         canal filter state (per axis)
3-5   y_c         canal filter state, dx_c/dt (per axis)
6-8   v_s         sensed vertical, m/s²
9-11  v̂_s         internal-model vertical, m/s²
12-14 x̂_c         internal canal filter state, rad/s
15-17 ĝ           internal gravity ĝ = K_vc·∫Δv dt (= K_vc·q of the spec), m/s²
18-20 g           true gravity (upward) in head axes, m/s²
21    m1          dMSI/dt, %/s
22    m0          MSI, %
====  ==========  =====================================================================

The algebraic loops (Δa → â, Δω → ω̂) are solved in closed form; the translational loop is written in
deviation form so that a rest state is reproduced bit-exactly:
``f̂ − v̂_s = [K_a·(f − g) + (ĝ − v̂_s) + K_ac·(f − v_s)] / (1 + K_ac)``.

Parameter array ``p`` is in :data:`msdata.svc.params.PARAMETER_FIELDS` order:
K_a, K_w, K_wc, K_vc, K_ac, tau, tau_d, tau_a, b, tau_I, P.

Every kernel works on one series with a fixed set of scalar/array locals allocated once: memory per
step is O(1); the outputs are written into arrays the caller allocated (``keep_all`` false → only the
output (MSI or MISC) and the conflict are written; the other output arrays may then have length 0).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np
from numba import prange
from numba.extending import overload

from msdata.svc import _jit  # sets the numba cache folder: before any kernel is defined

NSTATE = 23
G = 18  # first index of g
M1 = 21  # dMSI/dt, then MSI at M1 + 1


class MSIConstants(NamedTuple):
    """Loop-invariant constants of the MSI right-hand side (from :func:`constants`)."""

    K_a: float
    K_w: float
    K_wc: float
    K_vc: float
    K_ac: float
    inv_tau: float
    inv_td: float
    alpha: float
    beta: float
    inv_b2: float
    P: float
    c_ac: float
    c_wc: float
    inv_tau_I2: float  # noqa: N815
    two_tau_I: float  # noqa: N815


# ------------------------------------------------------------------- structures (compile-time hooks)


def _rhs(c, x, wx, wy, wz, fx, fy, fz, d, o, out):
    """Derivative ``d`` of state ``x`` under input ω (rad/s), f (m/s²) for the structure selected by
    the type of the constants ``c``; if ``out``, also the outputs ``o`` (11,): o[0:3] Δv, o[3:6] Δa,
    o[6:9] Δω, o[9] |Δv|, o[10] H. Implemented per structure through :func:`register_structure`."""
    raise NotImplementedError  # pragma: no cover - only compiled through its overloads


def _layout(c):
    """(number of states, first index of g, of v_s, of v̂_s) of the structure selected by ``c``."""
    raise NotImplementedError  # pragma: no cover


def _output(c, x):
    """The structure's output (MSI %, or MISC) from its state ``x``."""
    raise NotImplementedError  # pragma: no cover


def register_structure(name, constants_type, constants, rhs, output, nstate, vs, g, sickness_slots):
    """Teach the integrator a model structure and return its Python-side :class:`_jit.Structure`.

    Constants tuples of the NamedTuple class ``constants_type`` (made by the njit function
    ``constants`` from the parameter array) then select ``rhs`` (signature of :func:`_rhs`) and
    ``output`` (``output(c, x)``) when numba compiles the integrator. The state holds, from index
    ``vs``, the 15 states of :func:`_sensory` (v_s, v̂_s, x̂ of the internal canal, ĝ, g; so ``g`` is
    ``vs + 12``); ``sickness_slots`` are the states of the sickness stage.
    """
    if g != vs + 12:
        raise ValueError(f"structure {name}: g must follow the sensory block (g = vs + 12), got {g}")

    def selects(c):
        return getattr(c, "instance_class", None) is constants_type

    @overload(_rhs, inline="always")
    def _rhs_impl(c, x, wx, wy, wz, fx, fy, fz, d, o, out):
        return rhs if selects(c) else None

    @overload(_layout, inline="always")
    def _layout_impl(c):
        return (lambda c: (nstate, g, vs, vs + 3)) if selects(c) else None

    @overload(_output, inline="always")
    def _output_impl(c, x):
        return output if selects(c) else None

    return _jit.Structure(
        name=name,
        nstate=nstate,
        rest_slots=(vs, vs + 3, vs + 9, g),
        g_slot=g,
        sickness_slots=tuple(sickness_slots),
        constants=constants,
    )


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _sensory(c, x, V, wsx, wsy, wsz, wx, wy, wz, fx, fy, fz, d, o, out):
    """The part of the right-hand side both structures share, given the canal output ω_s: the
    canal–otolith LP, the internal model, the conflicts and the true gravity. Writes ``d[V:V+15]`` for
    the states v_s, v̂_s, x̂ (internal canal), ĝ = K_vc·∫Δv, g held from index ``V`` and, if ``out``,
    ``o`` (see :func:`_rhs`); returns the Hill value H. Uses the fields K_a, K_w, K_wc, K_vc, K_ac,
    inv_tau, inv_td, inv_b2, c_ac, c_wc of ``c``."""
    K_a = c.K_a
    K_w = c.K_w
    K_wc = c.K_wc
    K_vc = c.K_vc
    K_ac = c.K_ac
    inv_tau = c.inv_tau
    inv_td = c.inv_td
    c_ac = c.c_ac
    c_wc = c.c_wc
    vsx = x[V]
    vsy = x[V + 1]
    vsz = x[V + 2]
    vhx = x[V + 3]
    vhy = x[V + 4]
    vhz = x[V + 5]
    # sensed acceleration a_s = f − v_s ; true a = f − g
    asx = fx - vsx
    asy = fy - vsy
    asz = fz - vsz
    ax = fx - x[V + 12]
    ay = fy - x[V + 13]
    az = fz - x[V + 14]
    # f̂ − v̂_s (= â_s) in deviation form
    ehx = (K_a * ax + (x[V + 9] - vhx) + K_ac * asx) * c_ac
    ehy = (K_a * ay + (x[V + 10] - vhy) + K_ac * asy) * c_ac
    ehz = (K_a * az + (x[V + 11] - vhz) + K_ac * asz) * c_ac
    # internal canal: ω̂_s = [x̂_c + K_w ω + K_wc ω_s]/(1+K_wc) ; Δω = ω_s − ω̂_s ; ω̂ = K_w ω + K_wc Δω
    whx = (x[V + 6] + K_w * wx + K_wc * wsx) * c_wc
    why = (x[V + 7] + K_w * wy + K_wc * wsy) * c_wc
    whz = (x[V + 8] + K_w * wz + K_wc * wsz) * c_wc
    dwx = wsx - whx
    dwy = wsy - why
    dwz = wsz - whz
    # LP: dv_s = a_s/τ − ω_s × v_s ; internal LP: dv̂_s = (f̂ − v̂_s)/τ − ω̂_s × v̂_s
    _rotating_lp(d, V, asx, asy, asz, inv_tau, wsx, wsy, wsz, vsx, vsy, vsz)
    _rotating_lp(d, V + 3, ehx, ehy, ehz, inv_tau, whx, why, whz, vhx, vhy, vhz)
    # internal canal filter: dx̂_c = −(x̂_c + ω̂)/τ_d
    d[V + 6] = -(x[V + 6] + K_w * wx + K_wc * dwx) * inv_td
    d[V + 7] = -(x[V + 7] + K_w * wy + K_wc * dwy) * inv_td
    d[V + 8] = -(x[V + 8] + K_w * wz + K_wc * dwz) * inv_td
    # conflict and ĝ = K_vc ∫Δv
    dvx = vsx - vhx
    dvy = vsy - vhy
    dvz = vsz - vhz
    d[V + 9] = K_vc * dvx
    d[V + 10] = K_vc * dvy
    d[V + 11] = K_vc * dvz
    _true_gravity(x, V + 12, wx, wy, wz, d)
    u = (dvx * dvx + dvy * dvy + dvz * dvz) * c.inv_b2
    H = u / (1.0 + u)
    if out:
        _signals(o, dvx, dvy, dvz, asx - ehx, asy - ehy, asz - ehz, dwx, dwy, dwz, H)
    return H


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _rotating_lp(d, i, ax, ay, az, inv_tau, wx, wy, wz, vx, vy, vz):
    """A low-pass in rotating axes: d[i:i+3] = a/τ − ω × v."""
    d[i] = ax * inv_tau - (wy * vz - wz * vy)
    d[i + 1] = ay * inv_tau - (wz * vx - wx * vz)
    d[i + 2] = az * inv_tau - (wx * vy - wy * vx)


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _true_gravity(x, i, wx, wy, wz, d):
    """The true gravity g (``x[i:i+3]``): dg = −ω × g into ``d[i:i+3]``."""
    gx = x[i]
    gy = x[i + 1]
    gz = x[i + 2]
    d[i] = -(wy * gz - wz * gy)
    d[i + 1] = -(wz * gx - wx * gz)
    d[i + 2] = -(wx * gy - wy * gx)


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _signals(o, dvx, dvy, dvz, dax, day, daz, dwx, dwy, dwz, H):
    """The algebraic signals ``o`` (see :func:`_rhs`): Δv, Δa, Δω, |Δv| and H."""
    o[0] = dvx
    o[1] = dvy
    o[2] = dvz
    o[3] = dax
    o[4] = day
    o[5] = daz
    o[6] = dwx
    o[7] = dwy
    o[8] = dwz
    o[9] = math.sqrt(dvx * dvx + dvy * dvy + dvz * dvz)
    o[10] = H


# ------------------------------------------------------------------------------------ MSI structure


def _rhs_msi(c, x, wx, wy, wz, fx, fy, fz, d, o, out):
    """:func:`_rhs` of the MSI structure: canals with adaptation, the sensory part, the MSI lag
    P/(τ_I s + 1)² on H. (Compiled only inlined into the integrator.)"""
    alpha = c.alpha
    beta = c.beta
    # canal: ω_s = ω + α·y_c + β·x_c ;  dx_c = y_c ; dy_c = −α y_c − β x_c − ω
    wsx = wx + alpha * x[3] + beta * x[0]
    wsy = wy + alpha * x[4] + beta * x[1]
    wsz = wz + alpha * x[5] + beta * x[2]
    d[0] = x[3]
    d[1] = x[4]
    d[2] = x[5]
    d[3] = -alpha * x[3] - beta * x[0] - wx
    d[4] = -alpha * x[4] - beta * x[1] - wy
    d[5] = -alpha * x[5] - beta * x[2] - wz
    H = _sensory(c, x, 6, wsx, wsy, wsz, wx, wy, wz, fx, fy, fz, d, o, out)
    # MSI = P/(τ_I s + 1)² · H
    d[M1] = (c.P * H - x[M1 + 1] - c.two_tau_I * x[M1]) * c.inv_tau_I2
    d[M1 + 1] = x[M1]


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def constants(p):
    """Loop-invariant constants of the MSI right-hand side from the parameter array ``p`` (a tuple:
    no aliasing; its type :class:`MSIConstants` selects the MSI structure in the integrator)."""
    K_a, K_w, K_wc, K_vc, K_ac = p[0], p[1], p[2], p[3], p[4]
    tau, tau_d, tau_a, b, tau_I, P = p[5], p[6], p[7], p[8], p[9], p[10]
    return MSIConstants(
        K_a, K_w, K_wc, K_vc, K_ac,
        1.0 / tau, 1.0 / tau_d, 1.0 / tau_d + 1.0 / tau_a, 1.0 / (tau_d * tau_a), 1.0 / (b * b),
        P, 1.0 / (1.0 + K_ac), 1.0 / (1.0 + K_wc), 1.0 / (tau_I * tau_I), 2.0 * tau_I,
    )  # fmt: skip


MSI = register_structure(
    "MSI", MSIConstants, constants, _rhs_msi, lambda c, x: x[M1 + 1], NSTATE, vs=6, g=G,
    sickness_slots=(M1, M1 + 1),
)  # fmt: skip
"""The MSI structure (23 states): v_s, v̂_s, ĝ and g equal g0 at rest; sickness stage (dMSI/dt, MSI)."""


# ------------------------------------------------------------------------------------------ integrator


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _renorm_g(x, i, g_norm):
    """Project g (x[i:i+3]) back onto |g| = g_norm (skipped when already exact, to keep rest exact)."""
    n = math.sqrt(x[i] * x[i] + x[i + 1] * x[i + 1] + x[i + 2] * x[i + 2])
    if n != g_norm and n > 0.0:
        s = g_norm / n
        x[i] *= s
        x[i + 1] *= s
        x[i + 2] *= s


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _store(k, value, x, vsi, vhi, o, out, conflict, v_s, v_hat_s, delta_v, delta_a, delta_w, keep_all):
    """Write output ``value`` and the conflict of sample ``k``; with ``keep_all`` also v_s (``x`` from
    index ``vsi``), v̂_s (from ``vhi``), Δv, Δa, Δω."""
    out[k] = value
    conflict[k] = o[9]
    if keep_all:
        for j in range(3):
            v_s[k, j] = x[vsi + j]
            v_hat_s[k, j] = x[vhi + j]
            delta_v[k, j] = o[j]
            delta_a[k, j] = o[3 + j]
            delta_w[k, j] = o[6 + j]


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _rk4_step(c, x, xt, k1, k2, k3, k4, o, omega, f, k, h, ns):
    """One classical RK4 step of ``x`` from sample ``k`` to ``k + 1`` (``k1`` already the slope at
    sample k), the input interpolated linearly (midpoint input = mean of the two samples)."""
    h2 = 0.5 * h
    h6 = h / 6.0
    w1x = omega[k + 1, 0]
    w1y = omega[k + 1, 1]
    w1z = omega[k + 1, 2]
    f1x = f[k + 1, 0]
    f1y = f[k + 1, 1]
    f1z = f[k + 1, 2]
    wmx = 0.5 * (omega[k, 0] + w1x)
    wmy = 0.5 * (omega[k, 1] + w1y)
    wmz = 0.5 * (omega[k, 2] + w1z)
    fmx = 0.5 * (f[k, 0] + f1x)
    fmy = 0.5 * (f[k, 1] + f1y)
    fmz = 0.5 * (f[k, 2] + f1z)
    for i in range(ns):
        xt[i] = x[i] + h2 * k1[i]
    _rhs(c, xt, wmx, wmy, wmz, fmx, fmy, fmz, k2, o, False)
    for i in range(ns):
        xt[i] = x[i] + h2 * k2[i]
    _rhs(c, xt, wmx, wmy, wmz, fmx, fmy, fmz, k3, o, False)
    for i in range(ns):
        xt[i] = x[i] + h * k3[i]
    _rhs(c, xt, w1x, w1y, w1z, f1x, f1y, f1z, k4, o, False)
    for i in range(ns):
        x[i] += h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def run_series(omega, f, dt, c, x0, method, keep_all, out, conflict, v_s, v_hat_s, delta_v, delta_a, delta_w):
    """Integrate one series from the state ``x0`` (not modified); returns the final state (the state at
    the last sample). ``c`` is the structure's constants tuple (its type selects the structure).

    A non-finite input at any sample but the last makes the final state non-finite (NaN/inf enter the
    derivatives of the canal and v_s states linearly and never leave the state), so callers can validate
    the input after the run by checking the final state and the last sample.

    ``method`` 0 = forward Euler (the author's scheme: input held at t_k over [t_k, t_k+dt), |g|
    renormalised after each step); 1 = classical RK4 with the input interpolated linearly between samples
    (midpoint input = mean of the two samples), |g| renormalised after each step.
    Output k is the state at t_k with the algebraic signals computed from that state and input k.
    """
    ns, gi, vsi, vhi = _layout(c)
    n = omega.shape[0]
    x = x0.copy()
    g_norm = math.sqrt(x[gi] * x[gi] + x[gi + 1] * x[gi + 1] + x[gi + 2] * x[gi + 2])
    # g is normalised to the norm it has in the state (bit-identical to the computed norm of g0)
    k1 = np.empty(ns)
    k2 = np.empty(ns)
    k3 = np.empty(ns)
    k4 = np.empty(ns)
    xt = np.empty(ns)
    o = np.empty(11)
    h = dt
    for k in range(n):
        w0x = omega[k, 0]
        w0y = omega[k, 1]
        w0z = omega[k, 2]
        f0x = f[k, 0]
        f0y = f[k, 1]
        f0z = f[k, 2]
        _rhs(c, x, w0x, w0y, w0z, f0x, f0y, f0z, k1, o, True)
        _store(
            k, _output(c, x), x, vsi, vhi, o, out, conflict, v_s, v_hat_s, delta_v, delta_a, delta_w, keep_all
        )
        if k == n - 1:
            break
        if method == 0:
            for i in range(ns):
                x[i] += h * k1[i]
        else:
            _rk4_step(c, x, xt, k1, k2, k3, k4, o, omega, f, k, h, ns)
        _renorm_g(x, gi, g_norm)
    return x


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def run_batch(
    omega, f, dt, c, x0, method, keep_all, out, conflict, v_s, v_hat_s, delta_v, delta_a, delta_w, xfinal
):
    """:func:`run_series` over a leading batch axis (b, n, 3) from the states ``x0`` (b, nstate), in
    parallel over the batch (prange); the final states go to ``xfinal`` (b, nstate)."""
    nb_ = omega.shape[0]
    for i in prange(nb_):
        if keep_all:
            xfinal[i] = run_series(
                omega[i], f[i], dt, c, x0[i], method, keep_all, out[i], conflict[i],
                v_s[i], v_hat_s[i], delta_v[i], delta_a[i], delta_w[i],
            )  # fmt: skip
        else:
            xfinal[i] = run_series(
                omega[i], f[i], dt, c, x0[i], method, keep_all, out[i], conflict[i],
                v_s[0], v_hat_s[0], delta_v[0], delta_a[0], delta_w[0],
            )  # fmt: skip


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def settle(c, x, dt, max_steps):
    """The authors' converging initialisation, in place on ``x``: ``max_steps`` steps of forward Euler at
    step ``dt`` with the constant input ω = 0, f = g (the gravity held in ``x``), |g| renormalised after
    each step. Stops early only at a fixed point (a step that left ``x`` bit-identical: every further
    step would too). Returns (steps taken, Euclidean norm of the last step's change)."""
    ns, gi, _, _ = _layout(c)
    gx = x[gi]
    gy = x[gi + 1]
    gz = x[gi + 2]
    g_norm = math.sqrt(gx * gx + gy * gy + gz * gz)
    d = np.empty(ns)
    o = np.empty(11)
    xt = np.empty(ns)
    change = 0.0
    steps = 0
    while steps < max_steps:
        _rhs(c, x, 0.0, 0.0, 0.0, gx, gy, gz, d, o, False)
        for i in range(ns):
            xt[i] = x[i]
            x[i] += dt * d[i]
        _renorm_g(x, gi, g_norm)
        steps += 1
        s2 = 0.0
        same = True
        for i in range(ns):
            s2 += (x[i] - xt[i]) ** 2
            same = same and x[i] == xt[i]
        change = math.sqrt(s2)
        if same:
            break
    return steps, change


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def scan_time(t):
    """One pass over the times: (first non-finite index or −1, first non-increasing step index or −1,
    mean step, largest |step − mean step|, index of that step, max |t|)."""
    n = t.shape[0]
    bad = -1
    for k in range(n):
        if not math.isfinite(t[k]):
            bad = k
            break
    if bad >= 0:
        return bad, -1, 0.0, 0.0, 0, 0.0
    dt = (t[n - 1] - t[0]) / (n - 1)
    nonincr = -1
    dev = 0.0
    kdev = 0
    tmax = abs(t[0])
    for k in range(n - 1):
        s = t[k + 1] - t[k]
        if s <= 0.0 and nonincr < 0:
            nonincr = k
        e = abs(s - dt)
        if e > dev:
            dev = e
            kdev = k
        a = abs(t[k + 1])
        tmax = max(tmax, a)
    return -1, nonincr, dt, dev, kdev, tmax


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def first_nonfinite(a):
    """Flat index of the first non-finite value of a C-contiguous array, or −1."""
    flat = a.reshape(-1)
    for i in range(flat.shape[0]):
        if not math.isfinite(flat[i]):
            return i
    return -1


# ------------------------------------------------------------------ batches sampled at a few times (fits)


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def msi_rest_state(g0):
    """The MSI structure's rest equilibrium for gravity ``g0`` (3,): v_s = v̂_s = ĝ = g = g0, the rest 0
    (the same state as ``MSI.rest_state``, for kernels that start series themselves)."""
    x = np.zeros(NSTATE)
    for j in range(3):
        x[6 + j] = g0[j]
        x[9 + j] = g0[j]
        x[15 + j] = g0[j]
        x[G + j] = g0[j]
    return x


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def run_batch_sampled(omega, f, dt, p, method, i_omega, i_f, i_p, samples, msi_out):
    """:func:`run_series` for series i on stimulus ``omega[i_omega[i]]``, ``f[i_f[i]]`` (g0 = its first
    sample) with parameters ``p[i_p[i]]``, in parallel over the series; writes MSI at the sample indices
    ``samples`` (sorted) into ``msi_out[i]``. Memory: one (n,) MSI and conflict buffer per series in
    flight instead of the whole (b, n) outputs, and stimuli shared by several parameter sets."""
    nser = i_f.shape[0]
    n = f.shape[1]
    empty = np.empty((0, 3))
    for i in prange(nser):
        fi = f[i_f[i]]
        msi = np.empty(n)
        conflict = np.empty(n)
        run_series(
            omega[i_omega[i]], fi, dt, constants(p[i_p[i]]), msi_rest_state(fi[0]), method, False, msi,
            conflict, empty, empty, empty, empty, empty,
        )  # fmt: skip
        for k in range(samples.shape[0]):
            msi_out[i, k] = msi[samples[k]]


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _dv2(x):
    """|Δv|² = |v_s − v̂_s|² of a state (the Hill function's input before the 1/b² scaling)."""
    dvx = x[6] - x[9]
    dvy = x[7] - x[10]
    dvz = x[8] - x[11]
    return dvx * dvx + dvy * dvy + dvz * dvz


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def conflict_stages(omega, f, dt, p, g0, method, out):
    """Integrate one series exactly as :func:`run_series` and write |Δv|² at every stage of every step:
    ``out[k, j]`` for step k (t_k → t_k+1) and stage j (Euler: j = 0 only, the state at t_k; RK4:
    j = 0…3, the four stage states x, x + h/2·k1, x + h/2·k2, x + h·k3). The conflict does not depend on
    b, τ_I or P, so :func:`msi_from_stages` can then redo the MSI part of the scheme for any of them."""
    n = omega.shape[0]
    c = constants(p)
    x = msi_rest_state(g0)
    g_norm = math.sqrt(x[G] * x[G] + x[G + 1] * x[G + 1] + x[G + 2] * x[G + 2])
    k1 = np.empty(NSTATE)
    k2 = np.empty(NSTATE)
    k3 = np.empty(NSTATE)
    k4 = np.empty(NSTATE)
    xt = np.empty(NSTATE)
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
        out[k, 0] = _dv2(x)
        if method == 0:
            for i in range(NSTATE):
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
            for i in range(NSTATE):
                xt[i] = x[i] + h2 * k1[i]
            out[k, 1] = _dv2(xt)
            _rhs(c, xt, wmx, wmy, wmz, fmx, fmy, fmz, k2, o, False)
            for i in range(NSTATE):
                xt[i] = x[i] + h2 * k2[i]
            out[k, 2] = _dv2(xt)
            _rhs(c, xt, wmx, wmy, wmz, fmx, fmy, fmz, k3, o, False)
            for i in range(NSTATE):
                xt[i] = x[i] + h * k3[i]
            out[k, 3] = _dv2(xt)
            _rhs(c, xt, w1x, w1y, w1z, f1x, f1y, f1z, k4, o, False)
            for i in range(NSTATE):
                x[i] += h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
        _renorm_g(x, G, g_norm)


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def conflict_stages_batch(omega, f, dt, p, method, i_omega, out):
    """:func:`conflict_stages` for every stimulus ``f[i]`` (with ``omega[i_omega[i]]``, g0 = ``f[i, 0]``),
    in parallel; ``out`` is (m, n − 1, stages)."""
    for i in prange(f.shape[0]):
        conflict_stages(omega[i_omega[i]], f[i], dt, p, f[i, 0].copy(), method, out[i])


BLOCK = 2048
"""Steps per block of :func:`msi_from_stages` (a block of stage conflicts stays in cache for all rows)."""


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def lag_block_weights(phi, gamma):
    """Weights of the stage inputs of a block of :data:`BLOCK` steps on the lag state at its end:
    ``w[r, j, :] = Φ^(BLOCK−1−r)·Γ[:, j]`` (BLOCK, stages, 2), and ``Φ^BLOCK`` (2, 2)."""
    nst = gamma.shape[1]
    w = np.empty((BLOCK, nst, 2))
    v = gamma.copy()
    pw = np.eye(2)
    for r in range(BLOCK - 1, -1, -1):
        for j in range(nst):
            w[r, j, 0] = v[0, j]
            w[r, j, 1] = v[1, j]
            a = phi[0, 0] * v[0, j] + phi[0, 1] * v[1, j]
            v[1, j] = phi[1, 0] * v[0, j] + phi[1, 1] * v[1, j]
            v[0, j] = a
        pw = phi @ pw
    return w, pw


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _lag_steps(u, k0, k1, inv_b2, P, phi, gamma, m, samples, jj, out_row):
    """Advance the lag state ``m`` (m1, m0) step by step over steps k0…k1−1, recording samples."""
    nst = u.shape[1]
    ns = samples.shape[0]
    for k in range(k0, k1):
        while jj < ns and samples[jj] == k:
            out_row[jj] = m[1]
            jj += 1
        d1 = 0.0
        d0 = 0.0
        for j in range(nst):
            q = u[k, j] * inv_b2
            hq = P * (q / (1.0 + q))
            d1 += gamma[0, j] * hq
            d0 += gamma[1, j] * hq
        n1 = phi[0, 0] * m[0] + phi[0, 1] * m[1] + d1
        m[1] = phi[1, 0] * m[0] + phi[1, 1] * m[1] + d0
        m[0] = n1
    return jj


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy", fastmath={"contract", "reassoc"})
def msi_from_stages(stages, phi, gamma, wblk, pblk, lag, scale2, samples, msi_out):
    """The MSI part of the scheme, P/(τ_I s + 1)² on H = q/(1 + q), q = |Δv|²/b², from stored stage
    conflicts (:func:`conflict_stages`), for every row of ``lag`` on every stimulus.

    The scheme (RK4 or Euler) applied to this *linear* lag is a fixed recursion on (m1, m0):
    m ← Φ·m + Σ_j Γ_j·P·H_j over the stages j of each step (``phi[l]``, ``gamma[l]`` from
    :func:`lag_recursion`, one l per τ_I). Over a whole block of :data:`BLOCK` steps this is
    m ← Φ^BLOCK·m + P·Σ_r,j w[r, j]·H[r, j] (``wblk[l]``, ``pblk[l]`` from :func:`lag_block_weights`),
    a vectorised dot product; blocks holding an observation sample and the last partial block are
    stepped one by one. Rows ``lag[s] = (1/b², P, l)``; stimulus i uses 1/b²·``scale2[i]``. MSI at the
    sorted sample indices → ``msi_out[s, i]``. Parallel over the stimuli; each block of stage
    conflicts is read from memory once for all rows.
    """
    m_ = stages.shape[0]
    nsteps = stages.shape[1]
    nst = stages.shape[2]
    nrow = lag.shape[0]
    ns = samples.shape[0]
    for i in prange(m_):
        u = stages[i]
        flat = u.reshape(-1)
        state = np.zeros((nrow, 2))
        jj = np.zeros(nrow, dtype=np.int64)
        for k0 in range(0, nsteps, BLOCK):
            k1 = min(k0 + BLOCK, nsteps)
            j0 = jj[0]
            inside = k1 - k0 < BLOCK or (j0 < ns and samples[j0] < k1)
            for s in range(nrow):
                ib = lag[s, 0] * scale2[i]
                P = lag[s, 1]
                li = int(lag[s, 2])
                m = state[s]
                row = msi_out[s, i]
                if inside:
                    jj[s] = _lag_steps(u, k0, k1, ib, P, phi[li], gamma[li], m, samples, jj[s], row)
                    continue
                w = wblk[li].reshape(-1)
                a1 = 0.0
                a0 = 0.0
                base = k0 * nst
                for e in range(BLOCK * nst):
                    q = flat[base + e] * ib
                    hq = q / (1.0 + q)
                    a1 += w[2 * e] * hq
                    a0 += w[2 * e + 1] * hq
                pb = pblk[li]
                n1 = pb[0, 0] * m[0] + pb[0, 1] * m[1] + P * a1
                m[1] = pb[1, 0] * m[0] + pb[1, 1] * m[1] + P * a0
                m[0] = n1
        for s in range(nrow):
            while jj[s] < ns and samples[jj[s]] == nsteps:
                msi_out[s, i, jj[s]] = state[s, 1]
                jj[s] += 1


def lag_recursion(tau_I, dt, method):
    """Φ (2, 2) and Γ (2, stages) of one step of the scheme on the MSI lag with states (m1, m0):
    m1' = (u − m0 − 2 τ_I m1)/τ_I², m0' = m1 (u = P·H at each stage; RK4: 4 stages, Euler: 1).
    Built by applying the scheme's step to the unit states and the unit stage inputs (plain Python:
    it runs once per τ_I)."""

    def step(m1, m0, us):
        def d(a, b, uu):
            return (uu - b - 2.0 * tau_I * a) / (tau_I * tau_I), a

        if method == 0:
            a1, b1 = d(m1, m0, us[0])
            return m1 + dt * a1, m0 + dt * b1
        h2 = 0.5 * dt
        a1, b1 = d(m1, m0, us[0])
        a2, b2 = d(m1 + h2 * a1, m0 + h2 * b1, us[1])
        a3, b3 = d(m1 + h2 * a2, m0 + h2 * b2, us[2])
        a4, b4 = d(m1 + dt * a3, m0 + dt * b3, us[3])
        return (
            m1 + dt / 6.0 * (a1 + 2.0 * (a2 + a3) + a4),
            m0 + dt / 6.0 * (b1 + 2.0 * (b2 + b3) + b4),
        )

    nst = 1 if method == 0 else 4
    zero = [0.0] * nst
    phi = np.empty((2, 2))
    phi[:, 0] = step(1.0, 0.0, zero)
    phi[:, 1] = step(0.0, 1.0, zero)
    gamma = np.empty((2, nst))
    for j in range(nst):
        e = [0.0] * nst
        e[j] = 1.0
        gamma[:, j] = step(0.0, 0.0, e)
    return phi, gamma
