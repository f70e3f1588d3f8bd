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
   input (linear, as between samples), then, with RK4, the rest is integrated with adaptive steps
   (:func:`msdata.svc.model.continue_at_rest`: Dormand–Prince 5(4), error control relative to the
   deviation from the rest equilibrium) and read every ``rest_dt_s`` (default 0.05 s) through the
   method's dense output; against SciPy's DOP853 at rtol 1e-12 every peak agrees to a few 1e-9
   relative (``tests/test_svc_rest.py``), at about a tenth of the cost of fixed RK4 steps of 0.05 s,
   which ``rest_scheme="fixed"`` still takes (the fits' fast path, :mod:`msdata.svc.exposures`, redoes
   those steps one by one). Euler keeps the motion's step, as the author's scheme does.

:func:`simulate_exposure_ends` gives the exposures of several prefixes of one motion (a run window and
the same window with its end moved) from one integration of the motion.

The output (MSI, or MISC for the MISC set) at the end of the motion is ``end``; the largest over
motion and rest is ``peak``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import ParameterError, describe
from msdata.svc.model import as_vectors, continue_at_rest, continue_simulation, scan_time, simulate
from msdata.svc.params import DEFAULT_PARAMS, ModelParams, get_params

__all__ = [
    "DEFAULT_REST_DT_S",
    "REST_SCHEMES",
    "Exposure",
    "nearest_output_index",
    "rest_times",
    "simulate_exposure",
    "simulate_exposure_ends",
]

FloatArray = NDArray[np.float64]

DEFAULT_REST_DT_S = 0.05
"""Sample step of the RK4 rest continuation (and its step with ``rest_scheme="fixed"``), s."""

REST_SCHEMES = ("adaptive", "fixed")
"""How RK4 integrates the rest: adaptive steps read every ``rest_dt_s`` (default), or RK4 steps of
``rest_dt_s``."""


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
        Rest duration and its sample step, s.
    params, method, quantity
        The parameter set, the integration method and ``"msi"`` / ``"misc"``.
    rest_scheme
        How the rest was integrated: ``"adaptive"`` or ``"fixed"`` (:data:`REST_SCHEMES`; Euler:
        ``"fixed"``).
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
    rest_scheme: str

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


@dataclass(frozen=True)
class _RestSpec:
    """The rest after the motion: duration, sample step, scheme (the scheme used) and method."""

    rest_s: float
    step: float
    scheme: str
    method: Literal["rk4", "euler"]


def _rest_spec(
    method: Literal["rk4", "euler"], dt: float, rest_s: float, rest_dt_s: float | None, rest_scheme: str
) -> _RestSpec:
    if rest_scheme not in REST_SCHEMES:
        raise ParameterError(
            describe(
                "unknown rest scheme",
                field="rest_scheme",
                expected=" or ".join(map(repr, REST_SCHEMES)),
                found=repr(rest_scheme),
            )
        )
    step = (DEFAULT_REST_DT_S if method == "rk4" else dt) if rest_dt_s is None else float(rest_dt_s)
    if not (math.isfinite(step) and step > 0):
        raise ParameterError(
            describe("invalid rest step", field="rest_dt_s", expected="> 0 s", found=repr(rest_dt_s))
        )
    return _RestSpec(float(rest_s), step, rest_scheme if method == "rk4" else "fixed", method)


def _rest(
    state: FloatArray,
    w_last: FloatArray,
    f_last: FloatArray,
    rest_f: FloatArray,
    dt: float,
    n: int,
    params: ModelParams,
    spec: _RestSpec,
) -> FloatArray:
    """The output at the ``n`` rest samples: one step of ``dt`` taking the input from the last sample to
    (0, rest_f), then ``n − 1`` samples ``spec.step`` apart at that input (adaptive steps, or steps of
    ``spec.step``)."""
    zero = np.zeros(3)
    first, x1 = continue_simulation(state, [w_last, zero], [f_last, rest_f], dt, params, spec.method)
    if n == 1:
        return first[1:]
    if spec.scheme == "adaptive":
        out, _ = continue_at_rest(x1, rest_f, spec.step, n, params)
        return out
    w, f = np.zeros((n, 3)), np.tile(rest_f, (n, 1))
    out, _ = continue_simulation(x1, w, f, spec.step, params, spec.method)
    return out


def _exposure(
    t: FloatArray,
    output: FloatArray,
    state: FloatArray,
    last: tuple[FloatArray, FloatArray],
    g0: FloatArray,
    rest_f: FloatArray,
    dt: float,
    params: ModelParams,
    spec: _RestSpec,
) -> Exposure:
    """The exposure of a motion with samples ``t``, output ``output`` and final ``state`` (its last ω and
    f in ``last``), continued at rest by ``spec``."""
    t_rest = rest_times(float(t[-1]), dt, spec.rest_s, spec.step)
    n_rest = t_rest.size
    rest = _rest(state, last[0], last[1], rest_f, dt, n_rest, params, spec) if n_rest else np.empty(0)
    out = np.asarray(output, dtype=np.float64)
    k = int(np.argmax(out))
    peak, when = float(out[k]), float(t[k])
    if n_rest and float(rest.max()) > peak:
        j = int(np.argmax(rest))
        peak, when = float(rest[j]), float(t_rest[j])
    return Exposure(
        t=t,
        output=out,
        t_rest=t_rest,
        output_rest=rest,
        end=float(out[-1]),
        peak=peak,
        peak_time_s=when,
        g0=g0,
        rest_f=rest_f,
        rest_s=spec.rest_s,
        rest_dt_s=spec.step,
        params=params,
        method=spec.method,
        quantity=params.quantity,
        rest_scheme=spec.scheme,
    )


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
    rest_scheme: Literal["adaptive", "fixed"] = "adaptive",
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
        Rest sample step, s (default :data:`DEFAULT_REST_DT_S` for RK4, the motion's step for Euler).
    rest_scheme
        RK4 only: ``"adaptive"`` (default: adaptive steps, the output read every ``rest_dt_s``) or
        ``"fixed"`` (RK4 steps of ``rest_dt_s``).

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
    spec = _rest_spec(method, res.dt, rest_s, rest_dt_s, rest_scheme)
    last = (np.asarray(omega, dtype=np.float64)[-1], np.asarray(f, dtype=np.float64)[-1])
    return _exposure(res.t, res.output, res.state_end, last, g, fr, res.dt, res.params, spec)


def simulate_exposure_ends(
    t: ArrayLike,
    omega: ArrayLike,
    f: ArrayLike,
    *,
    g0: ArrayLike,
    ends: Sequence[int],
    rest_f: Sequence[ArrayLike],
    params: str | ModelParams | Mapping[str, Any] = DEFAULT_PARAMS,
    rest_s: float = 1500.0,
    method: Literal["rk4", "euler"] = "rk4",
    rest_dt_s: float | None = None,
    rest_scheme: Literal["adaptive", "fixed"] = "adaptive",
) -> list[Exposure]:
    """The exposures of several prefixes of one motion, the motion integrated once.

    Exposure j is :func:`simulate_exposure` over the first ``ends[j]`` samples with the rest at
    ``rest_f[j]``; here the motion is integrated in parts from one end to the next, each continuing the
    state where the one before stopped (the steps of one integration of the whole motion), and each rest
    continues from the state at its end. The results equal separate calls' to rounding: the motion takes
    the first prefix's step throughout (separate calls take each prefix's mean step, equal to a few
    ulp), and |g| is renormalised to its norm at the start of each part.

    Parameters
    ----------
    t, omega, f, g0
        The whole motion and the gravity at its start, as :func:`simulate_exposure`.
    ends
        Increasing sample counts, each in [2, len(t)].
    rest_f
        The rest input of each prefix, (3,) each (gravity in head axes at its last sample), m/s².
    params, rest_s, method, rest_dt_s, rest_scheme
        As :func:`simulate_exposure`.

    Returns
    -------
    list of Exposure
        One per end, in the order of ``ends``.
    """
    g = _vector("g0", g0)
    rests = [_vector(f"rest_f[{j}]", r) for j, r in enumerate(rest_f)]
    ta, wa, fa = _motion_arrays(t, omega, f)
    marks = _ends(ends, ta.size, len(rests))
    res = simulate(
        ta[: marks[0]], wa[: marks[0]], fa[: marks[0]], params=params, method=method, g0=g, keep=_keep(params)
    )
    assert res.state_end is not None
    outputs, state, a = [np.asarray(res.output, dtype=np.float64)], res.state_end, marks[0]
    exposures = []
    for j, b in enumerate(marks):
        if b > a:
            more, state = continue_simulation(state, wa[a - 1 : b], fa[a - 1 : b], res.dt, res.params, method)
            outputs.append(more[1:])
            a = b
        dt = float((ta[b - 1] - ta[0]) / (b - 1))  # the prefix's own step, as simulate takes it
        spec, last = _rest_spec(method, dt, rest_s, rest_dt_s, rest_scheme), (wa[b - 1], fa[b - 1])
        exposures.append(
            _exposure(ta[:b], np.concatenate(outputs), state, last, g, rests[j], dt, res.params, spec)
        )
    return exposures


def _motion_arrays(t: ArrayLike, omega: ArrayLike, f: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Times (uniform, checked as :func:`msdata.svc.simulate` does) and (n, 3) inputs of a motion."""
    ta, step, dev, kdev, tol = scan_time(t)
    if dev > tol:
        raise ParameterError(
            describe(
                "sample times are not uniform",
                field="t",
                expected=f"a constant step (mean step {step:.9g} s, tolerance {tol:.3g} s)",
                found=f"largest deviation {dev:.6g} s at step t[{kdev}] -> t[{kdev + 1}]",
            )
        )
    n = ta.size
    return ta, as_vectors("omega", "rad/s", omega, n), as_vectors("f", "m/s²", f, n)


def _ends(ends: Sequence[int], n: int, n_rest: int) -> list[int]:
    marks = [int(e) for e in ends]
    ok = marks and all(2 <= e <= n for e in marks) and all(a < b for a, b in itertools.pairwise(marks))
    if not ok or len(marks) != n_rest:
        raise ParameterError(
            describe(
                "unusable prefix ends",
                field="ends",
                expected=f"increasing sample counts in [2, {n}], one per rest_f ({n_rest})",
                found=repr(list(ends)),
            )
        )
    return marks


def _keep(params: str | ModelParams | Mapping[str, Any]) -> Literal["msi", "misc"]:
    return "misc" if get_params(params).quantity == "misc" else "msi"
