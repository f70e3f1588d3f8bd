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

The output (MSI, or MISC for the MISC set) at the end of the motion is ``end``; the largest over
motion and rest is ``peak``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import ParameterError, describe
from msdata.svc.model import continue_simulation, simulate
from msdata.svc.params import DEFAULT_PARAMS, ModelParams, get_params

__all__ = ["DEFAULT_REST_DT_S", "Exposure", "nearest_output_index", "rest_times", "simulate_exposure"]

FloatArray = NDArray[np.float64]

DEFAULT_REST_DT_S = 0.05
"""Step of the RK4 rest continuation, s."""


@dataclass(frozen=True, eq=False)
class Exposure:
    """The model's output over one exposure (motion then rest) (:func:`simulate_exposure`).

    The output is the MSI (%) for the MSI parameter sets and MISC (0–10) for the MISC set
    (``quantity`` says which); ``msi*`` are the MSI names of the same values and raise for MISC.

    Attributes
    ----------
    t, output
        Motion sample times (s, as given) and the output there (``output[0] == 0``: the start is at
        rest).
    t_rest, output_rest
        Times after ``t[-1]`` (s, same time axis) and the output during the rest.
    end
        Output at ``t[-1]``, the end of the motion.
    peak, peak_time_s
        Largest output over motion and rest, and when (s, same time axis as ``t``).
    g0, rest_f
        Gravity in head axes at the start (the rest equilibrium the model starts from) and the specific
        force held during the rest, m/s² (head axes x fwd, y left, z up).
    rest_s, rest_dt_s
        Rest duration and step, s.
    params, method, quantity
        The parameter set, the integration method and ``"msi"`` / ``"misc"``.
    """

    t: FloatArray
    output: FloatArray
    t_rest: FloatArray
    output_rest: FloatArray
    end: float
    peak: float
    peak_time_s: float
    g0: FloatArray
    rest_f: FloatArray
    rest_s: float
    rest_dt_s: float
    params: ModelParams
    method: str
    quantity: str

    def _msi(self, value: Any) -> Any:
        if self.quantity != "msi":
            from msdata.errors import QuantityError

            raise QuantityError(
                describe(
                    "this exposure has no MSI",
                    field="msi",
                    expected="an MSI parameter set",
                    found=f"{self.params.name!r}, whose output is {self.quantity!r}",
                    fix="use .output, .end, .peak",
                )
            )
        return value

    @property
    def msi(self) -> FloatArray:
        """The MSI during the motion, % (MSI sets only)."""
        return self._msi(self.output)

    def at(self, times_s: ArrayLike) -> FloatArray:
        """The output at given times (same time axis as ``t``), motion or rest.

        Each time takes the output of the nearest model sample (the motion samples ``t``, then the rest
        samples ``t_rest``; :func:`nearest_output_index`), as for observations elsewhere in
        :mod:`msdata.svc`. The model's time constants are seconds to minutes, so reading at the nearest
        sample (at most half a step away: 5 ms at 100 Hz, 25 ms in the rest) costs nothing.

        Parameters
        ----------
        times_s
            Times, s, within [t[0], last rest time] (half a step of tolerance at both ends).

        Returns
        -------
        numpy.ndarray
            The output (MSI %, or MISC) at each time, shape of ``times_s``.

        Raises
        ------
        ParameterError
            A time outside the motion and its rest, or not finite.
        """
        axis = np.concatenate([self.t, self.t_rest])
        idx = nearest_output_index(axis, times_s)
        return np.asarray(np.concatenate([self.output, self.output_rest])[idx], dtype=np.float64)

    @property
    def msi_rest(self) -> FloatArray:
        """The MSI during the rest, % (MSI sets only)."""
        return self._msi(self.output_rest)

    @property
    def msi_end(self) -> float:
        """MSI at the end of the motion, % (MSI sets only)."""
        return float(self._msi(self.end))

    @property
    def msi_peak(self) -> float:
        """Largest MSI over motion and rest, % (MSI sets only)."""
        return float(self._msi(self.peak))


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


def nearest_output_index(axis: FloatArray, times_s: ArrayLike) -> NDArray[np.int64]:
    """Index of the nearest sample of a model time ``axis`` (increasing; motion then rest samples) for
    each time; ties go to the earlier sample.

    >>> nearest_output_index(np.array([0.0, 0.01, 0.02, 0.07]), [0.004, 0.016, 0.05]).tolist()
    [0, 2, 3]

    Raises
    ------
    ParameterError
        A time that is not finite or lies outside [axis[0], axis[-1]] by more than half the neighbouring
        step.
    """
    ts = np.asarray(times_s, dtype=np.float64)
    flat = ts.reshape(-1)
    lo = axis[0] - 0.5 * (axis[1] - axis[0]) if axis.size > 1 else axis[0]
    hi = axis[-1] + 0.5 * (axis[-1] - axis[-2]) if axis.size > 1 else axis[-1]
    bad = ~np.isfinite(flat) | (flat < lo) | (flat > hi)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ParameterError(
            describe(
                "time outside the exposure and its rest",
                field=f"times_s[{i}]",
                expected=f"a time in [{axis[0]:.6g}, {axis[-1]:.6g}] s",
                found=repr(float(flat[i])),
            )
        )
    j = np.clip(np.searchsorted(axis, flat), 1, max(axis.size - 1, 1))
    left = axis[j - 1]
    right = axis[np.minimum(j, axis.size - 1)]
    idx = np.where((flat - left) <= (right - flat), j - 1, j)
    return np.asarray(np.minimum(idx, axis.size - 1), dtype=np.int64).reshape(ts.shape)


def rest_times(t_end: float, dt: float, rest_s: float, rest_dt_s: float) -> FloatArray:
    """Times of the rest samples after a motion ending at ``t_end`` (s): one step of the motion's step
    ``dt``, then steps of ``rest_dt_s``, covering ``rest_s`` (the axis of :attr:`Exposure.t_rest`)."""
    n_rest = _rest_steps(float(rest_s), dt, rest_dt_s)
    return np.asarray(float(t_end) + dt + rest_dt_s * np.arange(n_rest), dtype=np.float64)


def _rest_steps(rest_s: float, dt_motion: float, dt_rest: float) -> int:
    if not (math.isfinite(rest_s) and rest_s >= 0):
        raise ParameterError(
            describe("invalid rest duration", field="rest_s", expected="≥ 0 s", found=repr(rest_s))
        )
    if rest_s == 0:
        return 0
    return 1 + max(0, math.ceil((rest_s - dt_motion) / dt_rest - 1e-9))


def _rest(
    state: FloatArray,
    w_last: FloatArray,
    f_last: FloatArray,
    rest_f: FloatArray,
    dt: float,
    step: float,
    n: int,
    params: ModelParams,
    method: Literal["rk4", "euler"],
) -> FloatArray:
    """The output after each of the ``n`` rest steps: one step of ``dt`` taking the input from the last
    sample to (0, rest_f), then ``n − 1`` steps of ``step`` at that input."""
    zero = np.zeros(3)
    first, x1 = continue_simulation(state, [w_last, zero], [f_last, rest_f], dt, params, method)
    if n == 1:
        return first[1:]
    out, _ = continue_simulation(x1, np.zeros((n, 3)), np.tile(rest_f, (n, 1)), step, params, method)
    return out


def simulate_exposure(
    t: ArrayLike,
    omega: ArrayLike,
    f: ArrayLike,
    *,
    g0: ArrayLike,
    rest_f: ArrayLike,
    params: str | ModelParams | Mapping[str, Any] = DEFAULT_PARAMS,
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
        Parameter set (name, :class:`~msdata.svc.SVCParams`, :class:`~msdata.svc.MISCParams` or mapping).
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
    g = _vector("g0", g0)
    fr = _vector("rest_f", rest_f)
    res = simulate(t, omega, f, params=params, method=method, g0=g, keep=_keep(params))
    assert res.state_end is not None
    dt = res.dt
    step = (DEFAULT_REST_DT_S if method == "rk4" else dt) if rest_dt_s is None else float(rest_dt_s)
    if not (math.isfinite(step) and step > 0):
        raise ParameterError(
            describe("invalid rest step", field="rest_dt_s", expected="> 0 s", found=repr(rest_dt_s))
        )
    t_rest = rest_times(float(res.t[-1]), dt, float(rest_s), step)
    n_rest = t_rest.size
    rest = np.empty(0)
    if n_rest:
        w_last = np.asarray(omega, dtype=np.float64)[-1]
        f_last = np.asarray(f, dtype=np.float64)[-1]
        rest = _rest(res.state_end, w_last, f_last, fr, dt, step, n_rest, res.params, method)
    out = np.asarray(res.output, dtype=np.float64)
    k = int(np.argmax(out))
    peak, when = float(out[k]), float(res.t[k])
    if n_rest and float(rest.max()) > peak:
        j = int(np.argmax(rest))
        peak, when = float(rest[j]), float(t_rest[j])
    return Exposure(
        t=res.t,
        output=out,
        t_rest=t_rest,
        output_rest=rest,
        end=float(out[-1]),
        peak=peak,
        peak_time_s=when,
        g0=g,
        rest_f=fr,
        rest_s=float(rest_s),
        rest_dt_s=step,
        params=res.params,
        method=method,
        quantity=res.quantity,
    )


def _keep(params: str | ModelParams | Mapping[str, Any]) -> Literal["msi", "misc"]:
    return "misc" if get_params(params).quantity == "misc" else "msi"
