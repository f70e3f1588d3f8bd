"""The MISC structure of the SVC model (Inoue, Dang, Liu et al. 2025) for the shared numba integrator.
Private: use :func:`msdata.svc.simulate` with a MISC parameter set.

The integrator (Euler / RK4, |g| renormalisation, batches, converging initialisation) is
``msdata.svc._kernels``; it inlines :func:`rhs` and :func:`output` of this module when the constants
tuple it is given is a :class:`MISCConstants`.

State vector (22 scalars, head axes x fwd / y left / z up):

=====  ==========  ====================================================================
idx    name        meaning
=====  ==========  ====================================================================
0-2    x_scc       first-order canal state (ω_s = x_scc + ω), rad/s
3-5    v_s         sensed vertical, m/s²
6-8    v̂_s         internal-model vertical, m/s²
9-11   x̂_scc       internal canal state, rad/s
12-14  ĝ           internal gravity ĝ = K_vc·x_vc (x_vc = ∫Δv dt), m/s²
15-17  g           true gravity (upward) in head axes, m/s²
18     u_f         fast symptom path
19     u̇_f         its derivative, 1/s
20     u_s         slow symptom path
21     u̇_s         its derivative, 1/s
=====  ==========  ====================================================================

MISC = u_f + u_s. As in the MSI structure, the algebraic loops are solved in closed form and the
translational loop is in deviation form, ``f̂ − v̂_s = [K_a·(f − g) + (ĝ − v̂_s) + K_ac·(f − v_s)] /
(1 + K_ac)``, so that a rest state gives exactly zero derivatives.

Parameter array ``p`` is in :data:`msdata.svc.params.MISC_PARAMETER_FIELDS` order:
K_a, K_w, K_wc, K_vc, K_ac, tau, tau_d, b, beta1, beta2, K.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb

from msdata.svc import _jit  # sets the numba cache folder: import before any kernel is defined

NSTATE = 22
VS = 3  # first index of v_s
VH = 6  # first index of v̂_s
G = 15  # first index of g
UF = 18  # u_f, u̇_f, u_s, u̇_s from here


class MISCConstants(NamedTuple):
    """Loop-invariant constants of :func:`rhs` (from :func:`constants`)."""

    K_a: float
    K_w: float
    K_wc: float
    K_vc: float
    K_ac: float
    inv_tau: float
    inv_td: float
    inv_b2: float
    c_ac: float
    c_wc: float
    K: float
    inv_beta1_2: float
    two_beta1: float
    inv_beta2_2: float
    two_beta2: float


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def constants(p):
    """Loop-invariant constants from the parameter array ``p`` (a tuple: no aliasing; its type
    :class:`MISCConstants` selects this structure in the integrator)."""
    K_a, K_w, K_wc, K_vc, K_ac = p[0], p[1], p[2], p[3], p[4]
    tau, tau_d, b, beta1, beta2, K = p[5], p[6], p[7], p[8], p[9], p[10]
    return MISCConstants(
        K_a, K_w, K_wc, K_vc, K_ac, 1.0 / tau, 1.0 / tau_d, 1.0 / (b * b),
        1.0 / (1.0 + K_ac), 1.0 / (1.0 + K_wc),
        K, 1.0 / (beta1 * beta1), 2.0 * beta1, 1.0 / (beta2 * beta2), 2.0 * beta2,
    )  # fmt: skip


def rhs(c, x, wx, wy, wz, fx, fy, fz, d, o, out):
    """Derivative ``d`` (22,) of state ``x`` under input ω (rad/s), f (m/s²), with constants ``c``; if
    ``out``, also the outputs ``o`` (11,): o[0:3] Δv, o[3:6] Δa, o[6:9] Δω, o[9] |Δv|, o[10] H.
    (Compiled only inlined into the integrator of ``_kernels``.)"""
    K_a, K_w, K_wc, K_vc, K_ac, inv_tau, inv_td, inv_b2, c_ac, c_wc, K, ib1, tb1, ib2, tb2 = c

    # first-order canal: ω_s = x_scc + ω ; dx_scc = −ω_s/τ_d
    wsx = x[0] + wx
    wsy = x[1] + wy
    wsz = x[2] + wz
    d[0] = -wsx * inv_td
    d[1] = -wsy * inv_td
    d[2] = -wsz * inv_td

    vsx = x[3]
    vsy = x[4]
    vsz = x[5]
    vhx = x[6]
    vhy = x[7]
    vhz = x[8]
    # sensed acceleration a_s = f − v_s ; true a = f − g
    asx = fx - vsx
    asy = fy - vsy
    asz = fz - vsz
    ax = fx - x[15]
    ay = fy - x[16]
    az = fz - x[17]
    # f̂ − v̂_s (= â_s) in deviation form, ĝ = K_vc·x_vc held in x[12:15]
    ehx = (K_a * ax + (x[12] - vhx) + K_ac * asx) * c_ac
    ehy = (K_a * ay + (x[13] - vhy) + K_ac * asy) * c_ac
    ehz = (K_a * az + (x[14] - vhz) + K_ac * asz) * c_ac
    # internal canal: ω̂_s = [x̂_scc + K_w ω + K_wc ω_s]/(1+K_wc) ; Δω = ω_s − ω̂_s
    whx = (x[9] + K_w * wx + K_wc * wsx) * c_wc
    why = (x[10] + K_w * wy + K_wc * wsy) * c_wc
    whz = (x[11] + K_w * wz + K_wc * wsz) * c_wc
    dwx = wsx - whx
    dwy = wsy - why
    dwz = wsz - whz
    # LP: dv_s = a_s/τ − ω_s × v_s
    d[3] = asx * inv_tau - (wsy * vsz - wsz * vsy)
    d[4] = asy * inv_tau - (wsz * vsx - wsx * vsz)
    d[5] = asz * inv_tau - (wsx * vsy - wsy * vsx)
    # internal LP: dv̂_s = (f̂ − v̂_s)/τ − ω̂_s × v̂_s
    d[6] = ehx * inv_tau - (why * vhz - whz * vhy)
    d[7] = ehy * inv_tau - (whz * vhx - whx * vhz)
    d[8] = ehz * inv_tau - (whx * vhy - why * vhx)
    # internal canal: dx̂_scc = −(x̂_scc + K_w ω + K_wc Δω)/τ_d
    d[9] = -(x[9] + K_w * wx + K_wc * dwx) * inv_td
    d[10] = -(x[10] + K_w * wy + K_wc * dwy) * inv_td
    d[11] = -(x[11] + K_w * wz + K_wc * dwz) * inv_td
    # conflict and ĝ = K_vc·x_vc with dx_vc = Δv
    dvx = vsx - vhx
    dvy = vsy - vhy
    dvz = vsz - vhz
    d[12] = K_vc * dvx
    d[13] = K_vc * dvy
    d[14] = K_vc * dvz
    # true gravity: dg = −ω × g
    gx = x[15]
    gy = x[16]
    gz = x[17]
    d[15] = -(wy * gz - wz * gy)
    d[16] = -(wz * gx - wx * gz)
    d[17] = -(wx * gy - wy * gx)
    # symptom stage: β₂² ü_s + 2β₂ u̇_s + u_s = H ;  β₁² ü_f + 2β₁ u̇_f + u_f = K·H·u_s
    u = (dvx * dvx + dvy * dvy + dvz * dvz) * inv_b2
    H = u / (1.0 + u)
    d[18] = x[19]
    d[19] = (K * H * x[20] - x[18] - tb1 * x[19]) * ib1
    d[20] = x[21]
    d[21] = (H - x[20] - tb2 * x[21]) * ib2
    if not out:
        return
    o[0] = dvx
    o[1] = dvy
    o[2] = dvz
    o[3] = asx - ehx
    o[4] = asy - ehy
    o[5] = asz - ehz
    o[6] = dwx
    o[7] = dwy
    o[8] = dwz
    o[9] = math.sqrt(dvx * dvx + dvy * dvy + dvz * dvz)
    o[10] = H


def output(c, x):
    """MISC = u_f + u_s of state ``x`` (compiled only inlined into the integrator)."""
    return x[UF] + x[UF + 2]


MISC = _jit.Structure(
    name="MISC",
    nstate=NSTATE,
    rest_slots=(VS, VH, 12, G),
    g_slot=G,
    sickness_slots=(UF, UF + 1, UF + 2, UF + 3),
    constants=constants,
)
"""The MISC structure: v_s, v̂_s, ĝ and g equal g0 at rest; the sickness stage is u_f, u̇_f, u_s, u̇_s."""
