"""Gravity in head axes carried along a head rotation: the SVC model's true-gravity state on its own.

The model's state holds the true gravity in head axes, g, following dg/dt = −ω × g from its start value
(``docs/svc.md``). A synthetic head motion that keeps some rotations and drops others (the slalom
exposure of :mod:`msdata.pipeline.exposures`: the head's rotation inside the runs, rest outside) needs the
gravity that the model's own g state will hold, to build a consistent specific force f = g + a.
:func:`transport_gravity` integrates exactly that state with the model's integrator.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import ParameterError, describe

__all__ = ["transport_gravity"]


def transport_gravity(omega: ArrayLike, g0: ArrayLike, dt: float) -> NDArray[np.float64]:
    """Gravity in head axes at every sample of a head rotation, from ``g0`` at the first sample.

    Parameters
    ----------
    omega
        Head angular velocity, (n, 3), rad/s, head axes (x fwd, y left, z up), uniform samples.
    g0
        Gravity (upward) in head axes at the first sample, (3,), m/s².
    dt
        Sample step, s.

    Returns
    -------
    numpy.ndarray
        (n, 3) g, m/s²: dg/dt = −ω × g integrated as the SVC model integrates its g state (RK4, ω
        linear between samples, |g| kept at |g0|).

    Examples
    --------
    >>> w = np.tile([0.1, 0.0, 0.0], (101, 1))  # 0.1 rad/s roll for 1 s
    >>> g = transport_gravity(w, [0.0, 0.0, 9.81], 0.01)
    >>> np.round(g[-1], 6).tolist()  # the head rolled 0.1 rad right side down: gravity toward its +y
    [0.0, 0.979366, 9.760991]
    """
    from msdata.svc import _kernels_gravity

    w = np.ascontiguousarray(omega, dtype=np.float64)
    g = np.asarray(g0, dtype=np.float64)
    if w.ndim != 2 or w.shape[1] != 3 or not np.all(np.isfinite(w)):
        raise ParameterError(
            describe(
                "invalid head rotation", field="omega", expected="finite (n, 3) rad/s", found=f"{w.shape}"
            )
        )
    if g.shape != (3,) or not np.all(np.isfinite(g)) or not float(np.linalg.norm(g)) > 0:
        raise ParameterError(
            describe("invalid gravity", field="g0", expected="a finite non-zero (3,) vector", found=repr(g0))
        )
    if not (math.isfinite(dt) and dt > 0):
        raise ParameterError(describe("invalid step", field="dt", expected="> 0 s", found=repr(dt)))
    out = np.empty_like(w)
    _kernels_gravity.transport(w, g, float(dt), out)
    return out
