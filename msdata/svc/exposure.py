"""An exposure with physical boundaries: the SVC model from rest, through the motion, and on at rest.

A person sitting in a stopped car is at the model's rest equilibrium for the *true* direction of
gravity in their head axes; the motion starts from there, and after it the car is stopped again (ω = 0,
f = gravity in head axes at the final head orientation) while the MSI keeps rising for minutes
(second-order lag, τ_I = 720 s). :func:`simulate_exposure` runs exactly that:

1. the model starts at the rest equilibrium of ``g0`` (gravity in head axes at the first sample,
   upward, m/s²; *not* the first sample of f, which includes the car's acceleration when the motion
   starts while it speeds up);
2. it integrates the motion (ω, f at the samples, :func:`msdata.svc.simulate`);
3. it continues at rest for ``rest_s`` with ω = 0 and f = ``rest_f`` (gravity in head axes at the last
   sample): one step of the motion's sample step takes the input from the last sample to the rest
   input (linear, as between samples), then steps of ``rest_dt_s`` (default 0.05 s with RK4: the rest
   dynamics are slow and smooth, so the coarse step changes the peak by < 1e-8 relative; Euler keeps the
   motion's step, as the author's scheme does).

The MSI at the end of the motion is ``msi_end``; the largest MSI over motion and rest is ``msi_peak``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import ParameterError, describe
from msdata.svc.model import simulate
from msdata.svc.params import DEFAULT_PARAMS, SVCParams

__all__ = ["DEFAULT_REST_DT_S", "Exposure", "simulate_exposure"]

FloatArray = NDArray[np.float64]

DEFAULT_REST_DT_S = 0.05
"""Step of the RK4 rest continuation, s."""


@dataclass(frozen=True, eq=False)
class Exposure:
    """The MSI of one exposure (motion then rest), in % (:func:`simulate_exposure`).

    Attributes
    ----------
    t, msi
        Motion sample times (s, as given) and the MSI there (``msi[0] == 0``: the start is at rest).
    t_rest, msi_rest
        Times after ``t[-1]`` (s, same time axis) and the MSI during the rest.
    msi_end
        MSI at ``t[-1]``, the end of the motion, %.
    msi_peak, peak_time_s
        Largest MSI over motion and rest, %, and when (s, same time axis as ``t``).
    g0, rest_f
        Gravity in head axes at the start (the rest equilibrium the model starts from) and the specific
        force held during the rest, m/s² (head axes x fwd, y left, z up).
    rest_s, rest_dt_s
        Rest duration and step, s.
    params, method
        The parameter set and the integration method.
    """

    t: FloatArray
    msi: FloatArray
    t_rest: FloatArray
    msi_rest: FloatArray
    msi_end: float
    msi_peak: float
    peak_time_s: float
    g0: FloatArray
    rest_f: FloatArray
    rest_s: float
    rest_dt_s: float
    params: SVCParams
    method: str


def _vector(name: str, v: ArrayLike) -> FloatArray:
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or not float(np.linalg.norm(a)) > 0:
        raise ParameterError(
            describe(
                f"{name} is not a usable gravity vector",
                field=name,
                expected="a finite non-zero (3,) vector in head axes, m/s² (upright: (0, 0, 9.81))",
                found=repr(v),
            )
        )
    return a


def _rest_steps(rest_s: float, dt_motion: float, dt_rest: float) -> int:
    if not (math.isfinite(rest_s) and rest_s >= 0):
        raise ParameterError(
            describe("invalid rest duration", field="rest_s", expected="≥ 0 s", found=repr(rest_s))
        )
    if rest_s == 0:
        return 0
    return 1 + max(0, math.ceil((rest_s - dt_motion) / dt_rest - 1e-9))


def simulate_exposure(
    t: ArrayLike,
    omega: ArrayLike,
    f: ArrayLike,
    *,
    g0: ArrayLike,
    rest_f: ArrayLike,
    params: str | SVCParams | Mapping[str, Any] = DEFAULT_PARAMS,
    rest_s: float = 1500.0,
    method: Literal["rk4", "euler"] = "rk4",
    rest_dt_s: float | None = None,
) -> Exposure:
    """The SVC model over one exposure: rest equilibrium of ``g0`` → the motion → rest at ``rest_f``.

    Parameters
    ----------
    t, omega, f
        The motion: uniform sample times (n ≥ 2), s; head angular velocity, (n, 3), rad/s; specific
        force, (n, 3), m/s²; head axes (x fwd, y left, z up), as :func:`msdata.svc.simulate`.
    g0
        Gravity (upward) in head axes at ``t[0]``, (3,), m/s²: the model starts at its rest equilibrium.
    rest_f
        Specific force during the rest after the motion, (3,), m/s² (the car stopped: gravity in head
        axes at the final head orientation).
    params
        Parameter set (name, :class:`~msdata.svc.SVCParams` or mapping).
    rest_s
        Rest after the motion, s (0: none; the peak is then the maximum within the motion).
    method
        ``"rk4"`` (default) or ``"euler"`` (the author's scheme, also during the rest).
    rest_dt_s
        Rest step, s (default :data:`DEFAULT_REST_DT_S` for RK4, the motion's step for Euler).

    Returns
    -------
    Exposure

    Examples
    --------
    >>> t = np.arange(0, 10, 0.01)
    >>> f = np.tile([0.0, 0.0, 9.81], (t.size, 1)); f[:, 1] = 2.0 * np.sin(2 * np.pi * 0.3 * t)
    >>> up = [0.0, 0.0, 9.81]
    >>> e = simulate_exposure(t, np.zeros_like(f), f, g0=up, rest_f=up)
    >>> bool(e.msi_peak > 10 * e.msi_end > 0), round(e.peak_time_s / 60)
    (True, 12)
    """
    from msdata.svc import _rest

    g = _vector("g0", g0)
    fr = _vector("rest_f", rest_f)
    res = simulate(t, omega, f, params=params, method=method, g0=g, keep="msi")
    assert res.state_end is not None
    dt = res.dt
    step = (DEFAULT_REST_DT_S if method == "rk4" else dt) if rest_dt_s is None else float(rest_dt_s)
    if not (math.isfinite(step) and step > 0):
        raise ParameterError(
            describe("invalid rest step", field="rest_dt_s", expected="> 0 s", found=repr(rest_dt_s))
        )
    n_rest = _rest_steps(float(rest_s), dt, step)
    msi_rest = np.empty(n_rest)
    t_end = float(res.t[-1])
    t_rest = np.asarray(t_end + dt + step * np.arange(n_rest), dtype=np.float64)
    if n_rest:
        w_last = np.ascontiguousarray(np.asarray(omega, dtype=np.float64)[-1])
        f_last = np.ascontiguousarray(np.asarray(f, dtype=np.float64)[-1])
        _rest.rest(
            np.ascontiguousarray(res.state_end), w_last, f_last, fr, dt, step,
            res.params.as_array(), 0 if method == "euler" else 1, msi_rest,
        )  # fmt: skip
    msi = np.asarray(res.msi, dtype=np.float64)
    k = int(np.argmax(msi))
    peak, when = float(msi[k]), float(res.t[k])
    if n_rest and float(msi_rest.max()) > peak:
        j = int(np.argmax(msi_rest))
        peak, when = float(msi_rest[j]), float(t_rest[j])
    return Exposure(
        t=res.t, msi=msi, t_rest=t_rest, msi_rest=msi_rest, msi_end=float(msi[-1]), msi_peak=peak,
        peak_time_s=when, g0=g, rest_f=fr, rest_s=float(rest_s), rest_dt_s=step, params=res.params,
        method=method,
    )  # fmt: skip
