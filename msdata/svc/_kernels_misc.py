"""The MISC structure of the SVC model (Inoue, Dang, Liu et al. 2025) for the shared numba integrator.
Private: use :func:`msdata.svc.simulate` with a MISC parameter set.

The integrator (Euler / RK4, |g| renormalisation, batches, converging initialisation) and the sensory /
internal-model part of the right-hand side are ``msdata.svc._kernels``; this module adds the first-order
canals and the symptom stage, and registers the structure, so that the integrator inlines :func:`rhs`
and :func:`output` when the constants tuple it is given is a :class:`MISCConstants`. Import this module
before running the integrator with MISC constants (``msdata.svc.model`` does).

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

from typing import NamedTuple

import numba as nb

from msdata.svc import _kernels  # the integrator; importing it also sets the numba cache folder

NSTATE = 22
VS = 3  # first index of v_s (then v̂_s, x̂_scc, ĝ, g: the sensory block of _kernels._sensory)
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
    """The MISC right-hand side (signature of ``_kernels._rhs``): first-order canals, the shared
    sensory part, the symptom stage. (Compiled only inlined into the integrator.)"""
    inv_td = c.inv_td
    # first-order canal: ω_s = x_scc + ω ; dx_scc = −ω_s/τ_d
    wsx = x[0] + wx
    wsy = x[1] + wy
    wsz = x[2] + wz
    d[0] = -wsx * inv_td
    d[1] = -wsy * inv_td
    d[2] = -wsz * inv_td
    H = _kernels._sensory(c, x, VS, wsx, wsy, wsz, wx, wy, wz, fx, fy, fz, d, o, out)
    # symptom stage: β₂² ü_s + 2β₂ u̇_s + u_s = H ;  β₁² ü_f + 2β₁ u̇_f + u_f = K·H·u_s
    d[UF] = x[UF + 1]
    d[UF + 1] = (c.K * H * x[UF + 2] - x[UF] - c.two_beta1 * x[UF + 1]) * c.inv_beta1_2
    d[UF + 2] = x[UF + 3]
    d[UF + 3] = (H - x[UF + 2] - c.two_beta2 * x[UF + 3]) * c.inv_beta2_2


def output(c, x):
    """MISC = u_f + u_s of state ``x`` (compiled only inlined into the integrator)."""
    return x[UF] + x[UF + 2]


MISC = _kernels.register_structure(
    "MISC", MISCConstants, constants, rhs, output, NSTATE, vs=VS, g=G,
    sickness_slots=(UF, UF + 1, UF + 2, UF + 3),
)  # fmt: skip
"""The MISC structure (22 states): v_s, v̂_s, ĝ and g equal g0 at rest; sickness stage u_f, u̇_f, u_s,
u̇_s."""
