"""Public API of the 6-DOF SVC model: :func:`simulate`, :class:`SVCResult`, :func:`resample_input`.

Frames and units: head-fixed axes x forward, y left, z up (ISO 8855 / REP-103); ω in rad/s (head angular
velocity in head axes); f is the specific force (gravito-inertial acceleration a + g, what a head
accelerometer reads) in m/s², +9.81 on z when upright at rest; MSI in percent; the conflict |Δv| in m/s².
The equations are those of ``docs/svc.md`` (Kamiji et al. 2007 as used by Wada, Fujisawa & Doi 2018).

The options of :func:`simulate`:

- ``params``: ``"wada2018"`` (default), ``"wada2018_driver"``, ``"inoue2023"`` (MSI sets, output MSI in
  %), ``"inoue2025_misc"`` (the MISC structure of Inoue et al. 2025, output MISC on the 0–10 misery
  scale), an :class:`~msdata.svc.SVCParams` / :class:`~msdata.svc.MISCParams` or a mapping. The
  ``overrides`` are field names of the set's class (:data:`~msdata.svc.PARAMETER_FIELDS` /
  :data:`~msdata.svc.MISC_PARAMETER_FIELDS`), e.g. ``K_a=0.5`` or, for a MISC set, ``b_m_s2=2.5``.
- ``method``: ``"rk4"`` is classical Runge–Kutta 4 at the sample step with the input interpolated
  linearly between samples; it agrees with a tight-tolerance adaptive solver to ~1e-6 relative on the
  output at 100 Hz. ``"euler"`` is the author's reference scheme (forward Euler, input held over each
  step), a few percent off near the model's resonance for the MSI, 5–40 % for MISC (its symptom stage
  amplifies the error); use it to compare with published numbers.
- ``dt``: if given, the input is first resampled onto ``t[0] + k·dt`` by linear interpolation and the
  model runs at that step (``result.resampled`` is True and the log says so), unless ``t`` is already
  uniform with that step. If ``None``, ``t`` must be uniform (relative tolerance 1e-6 of the step).
- ``g0``: ``None`` takes the first sample of ``f`` (the model starts at the rest equilibrium of that head
  orientation), ``"upright"`` takes (0, 0, 9.81). The true-gravity state keeps the norm |g0|.
- ``init``: ``"equilibrium"`` is the exact rest equilibrium for g0 (canal states 0, v_s = v̂_s = ĝ = g =
  g0, sickness states 0). ``"converge"`` is the authors' scheme: from that state, ``converge_s``
  (default 1800 s = the authors' 30 min) of forward Euler at 0.01 s with the constant input ω = 0,
  f = g0, then g = g0 and the sickness states set to 0. The rest state is an exact equilibrium of both
  structures (all derivatives vanish, bit-exactly in the kernels' deviation form), so the first step
  changes nothing, the run stops there and the results are bit-identical to ``"equilibrium"``; the
  option reproduces the authors' procedure literally (the log records it).
- ``n_jobs``: numba ``prange`` over the series of a batch; ignored for a single series.
- ``keep``: ``"msi"`` (MSI sets) or ``"misc"`` (MISC sets) stores only the output and the conflict
  (memory 2 floats per sample and series).

>>> t = np.arange(0, 60, 0.01)
>>> float(simulate(t, np.zeros((t.size, 3)), np.tile([0.0, 0.0, 9.81], (t.size, 1))).msi_peak)
0.0
>>> f = np.zeros((t.size, 3)); f[:, 2] = 9.81; f[:, 1] = 2.0 * np.sin(2 * np.pi * 0.2 * t)
>>> misc = simulate(t, np.zeros_like(f), f, params="inoue2025_misc")
>>> misc.quantity, bool(misc.misc_end > 0), misc.misc is misc.output
('misc', True, True)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import DataQualityError, ParameterError, QuantityError, describe
from msdata.svc.params import DEFAULT_PARAMS, MISCParams, ModelParams, get_params

if TYPE_CHECKING:
    import pandas as pd

    from msdata.svc._jit import Structure

__all__ = [
    "METHODS",
    "REST_RTOL",
    "SVCResult",
    "continue_at_rest",
    "continue_simulation",
    "resample_input",
    "simulate",
]

FloatArray = NDArray[np.float64]

METHODS: Mapping[str, int] = {"rk4": 1, "euler": 0}
"""Integration methods: ``"rk4"`` (default, accurate) and ``"euler"`` (the author's reference scheme)."""

KEEP = ("all", "msi", "misc")
"""``keep`` options: everything, or only the output of an MSI set (``"msi"``) / a MISC set (``"misc"``)."""

INITS = ("equilibrium", "converge")
"""``init`` options of :func:`simulate`."""

CONVERGE_S = 1800.0
"""Default length of the converging initialisation, s (the authors' 30 min)."""
CONVERGE_DT_S = 0.01
"""Step of the converging initialisation (forward Euler), s."""

_UNIFORM_RTOL = 1e-6

REST_RTOL = 1e-8
"""Tolerance of :func:`continue_at_rest`: local error of each state per step relative to its deviation
from the rest equilibrium (see ``msdata/svc/_kernels_rest.py``); the output then errs by a few 1e-9
relative (``tests/test_svc_rest.py``)."""


@dataclass(frozen=True, eq=False)
class SVCResult:
    """Output of :func:`simulate`: the sickness output (MSI or MISC), conflict and internal signals.

    Arrays have shape (n,) / (n, 3) for one series and (b, n) / (b, n, 3) for a batch; index k is the
    model state at ``t[k]`` (index 0 is the initial rest state, so the output at index 0 is 0). Vectors
    are in head axes (x fwd, y left, z up).

    What the output is depends on the parameter set (``quantity``): the MSI sets predict the motion
    sickness incidence (%), the MISC sets (:class:`~msdata.svc.MISCParams`) the 0–10 misery scale.
    ``msi`` and ``misc`` give the output under its own name only: ``misc`` is ``None`` for an MSI set,
    and reading ``msi`` (or ``msi_end``, ``msi_peak``) of a MISC result raises
    :class:`~msdata.errors.QuantityError` (an ``AttributeError``, so ``getattr(res, "msi", None)`` is
    ``None``), rather than passing the MISC off as an MSI.

    Attributes
    ----------
    t
        Times of the samples the model ran on, (n,), s (the input times, or the resampled grid).
    output
        The model's sickness output: MSI in % (``quantity == "msi"``) or MISC, 0–10 rating
        (``quantity == "misc"``).
    conflict
        Vertical conflict |Δv| = |v_s − v̂_s|, m/s².
    v_s, v_hat_s
        Sensed and internally estimated vertical (gravito-inertial) vectors, m/s² (``None`` with
        ``keep`` other than ``"all"``).
    delta_v, delta_a
        Conflicts Δv = v_s − v̂_s and Δa = a_s − â_s, m/s² (``None`` unless ``keep="all"``).
    delta_omega
        Conflict Δω = ω_s − ω̂_s, rad/s (``None`` unless ``keep="all"``).
    params
        The resolved, frozen parameter set (:class:`~msdata.svc.SVCParams` or
        :class:`~msdata.svc.MISCParams`).
    method
        ``"rk4"`` or ``"euler"``.
    dt
        Integration step (= sample step of ``t``), s.
    g0
        Initial gravity vector(s) in head axes, (3,) or (b, 3), m/s².
    init
        ``"equilibrium"`` or ``"converge"`` (see :func:`simulate`).
    resampled
        True when the input was resampled onto a uniform grid (``simulate(..., dt=...)``).
    state_end
        The model state at ``t[-1]``, (23,) or (b, 23) (layout in :mod:`msdata.svc._kernels`), to
        continue a simulation (:func:`msdata.svc.simulate_exposure` continues it at rest).
    log
        One line per processing step (method, step, resampling, initial state).
    """

    t: FloatArray
    output: FloatArray
    conflict: FloatArray
    params: ModelParams
    method: str
    dt: float
    g0: FloatArray
    v_s: FloatArray | None = None
    v_hat_s: FloatArray | None = None
    delta_v: FloatArray | None = None
    delta_a: FloatArray | None = None
    delta_omega: FloatArray | None = None
    init: str = "equilibrium"
    resampled: bool = False
    log: tuple[str, ...] = field(default=())
    state_end: FloatArray | None = None

    @property
    def quantity(self) -> Literal["msi", "misc"]:
        """``"msi"`` (output in %) or ``"misc"`` (output on the 0–10 misery scale), from the set."""
        return self.params.quantity

    @property
    def is_batch(self) -> bool:
        """True for a batch result (leading batch axis)."""
        return self.output.ndim == 2

    @property
    def msi(self) -> FloatArray:
        """Motion sickness incidence, %, (n,) or (b, n); raises QuantityError for a MISC set."""
        return self._named("msi")

    @property
    def misc(self) -> FloatArray | None:
        """MISC (0–10 misery scale), (n,) or (b, n); ``None`` for an MSI set."""
        return self.output if self.quantity == "misc" else None

    @property
    def msi_end(self) -> float | FloatArray:
        """MSI at the last sample ``t[-1]``, % (float, or (b,) for a batch)."""
        return _end(self._named("msi"))

    @property
    def msi_peak(self) -> float | FloatArray:
        """Largest MSI over the run, % (float, or (b,) for a batch)."""
        return _peak(self._named("msi"))

    @property
    def misc_end(self) -> float | FloatArray:
        """MISC at the last sample ``t[-1]`` (float, or (b,) for a batch); raises for an MSI set."""
        return _end(self._named("misc"))

    @property
    def misc_peak(self) -> float | FloatArray:
        """Largest MISC over the run (float, or (b,) for a batch); raises for an MSI set."""
        return _peak(self._named("misc"))

    @property
    def peak_time_s(self) -> float | FloatArray:
        """Time of the largest output (MSI or MISC, first occurrence), s (float, or (b,) for a batch)."""
        i = np.argmax(self.output, axis=-1)
        v = self.t[i]
        return float(v) if np.ndim(v) == 0 else np.asarray(v)

    def _named(self, quantity: Literal["msi", "misc"]) -> FloatArray:
        if self.quantity != quantity:
            other = self.quantity
            raise QuantityError(
                describe(
                    f"this result holds {other.upper()}, not {quantity.upper()}",
                    field=quantity,
                    expected=f"a result of a parameter set that predicts {quantity.upper()}",
                    found=f"set {self.params.name!r} ({type(self.params).__name__}), which predicts "
                    f"{other.upper()}",
                    fix=f"read result.{other} / result.{other}_end / result.{other}_peak, or result.output",
                )
            )
        return self.output

    def to_frame(self) -> pd.DataFrame:
        """A tidy DataFrame, one row per sample (and series), units in the column names.

        Columns: ``series`` (batch only), ``t_s``, ``msi_pct`` (MSI sets) or ``misc`` (MISC sets, 0–10),
        ``conflict_m_s2``, then when kept ``v_s_{x,y,z}_m_s2``, ``v_hat_s_{x,y,z}_m_s2``,
        ``delta_v_{x,y,z}_m_s2``, ``delta_a_{x,y,z}_m_s2``, ``delta_omega_{x,y,z}_rad_s`` (head axes
        x fwd / y left / z up).
        """
        import pandas as pd

        nb = self.output.shape[0] if self.is_batch else 1
        n = self.t.size
        cols: dict[str, Any] = {}
        if self.is_batch:
            cols["series"] = np.repeat(np.arange(nb), n)
        cols["t_s"] = np.tile(self.t, nb)
        cols["msi_pct" if self.quantity == "msi" else "misc"] = self.output.reshape(-1)
        cols["conflict_m_s2"] = self.conflict.reshape(-1)
        for name, unit in (
            ("v_s", "m_s2"),
            ("v_hat_s", "m_s2"),
            ("delta_v", "m_s2"),
            ("delta_a", "m_s2"),
            ("delta_omega", "rad_s"),
        ):
            arr = getattr(self, name)
            if arr is None:
                continue
            flat = arr.reshape(-1, 3)
            for j, ax in enumerate("xyz"):
                cols[f"{name}_{ax}_{unit}"] = flat[:, j]
        return pd.DataFrame(cols)


def _end(a: FloatArray) -> float | FloatArray:
    v = a[..., -1]
    return float(v) if v.ndim == 0 else np.array(v)


def _peak(a: FloatArray) -> float | FloatArray:
    v = a.max(axis=-1)
    return float(v) if np.ndim(v) == 0 else np.asarray(v)


# ---------------------------------------------------------------------------------------------- input


def _as_time(t: ArrayLike) -> FloatArray:
    return scan_time(t)[0]


def scan_time(t: ArrayLike) -> tuple[FloatArray, float, float, int, float]:
    """Validate times; returns (t, mean step, largest |step − mean|, index of that step, tolerance)."""
    from msdata.svc import _kernels

    try:
        ta = np.ascontiguousarray(t, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ParameterError(
            describe("times are not numeric", field="t", expected="an (n,) float array, s", found=str(exc))
        ) from None
    if ta.ndim != 1:
        raise ParameterError(
            describe(
                "times have the wrong shape", field="t", expected="a 1-D (n,) array, s", found=str(ta.shape)
            )
        )
    if ta.size < 2:
        raise ParameterError(
            describe("too few samples", field="t", expected="n >= 2 samples", found=f"n = {ta.size}")
        )
    bad, nonincr, step, dev, kdev, tmax = _kernels.scan_time(ta)
    if bad >= 0:
        raise ParameterError(
            describe(
                "times are not finite", field="t", expected="finite seconds", found=f"{ta[bad]} at t[{bad}]"
            )
        )
    if nonincr >= 0:
        k = nonincr
        raise ParameterError(
            describe(
                "times are not strictly increasing",
                field="t",
                expected="t[k+1] > t[k]",
                found=f"t[{k}] = {ta[k]!r}, t[{k + 1}] = {ta[k + 1]!r}",
            )
        )
    tol = max(_UNIFORM_RTOL * step, 8.0 * np.finfo(np.float64).eps * tmax)
    return ta, float(step), float(dev), int(kdev), float(tol)


def as_vectors(name: str, unit: str, a: ArrayLike, n: int, check_finite: bool = True) -> FloatArray:
    try:
        arr = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ParameterError(
            describe(f"{name} is not numeric", field=name, expected=f"(n, 3) floats, {unit}", found=str(exc))
        ) from None
    if arr.ndim not in (2, 3) or arr.shape[-1] != 3 or arr.shape[-2] != n:
        raise ParameterError(
            describe(
                f"{name} has the wrong shape",
                field=name,
                expected=f"({n}, 3) or (b, {n}, 3) to match {n} time samples ({unit}, head axes "
                "x fwd / y left / z up)",
                found=str(arr.shape),
            )
        )
    arr = np.ascontiguousarray(arr)
    if check_finite:
        require_finite(name, arr)
    return arr


def require_finite(name: str, arr: FloatArray) -> None:
    from msdata.svc import _kernels

    first = int(_kernels.first_nonfinite(arr))
    if first >= 0:
        idx = tuple(int(i) for i in np.unravel_index(first, arr.shape))
        where = f"{name}[{', '.join(map(str, idx))}]"
        raise ParameterError(
            describe(
                f"{name} has non-finite values",
                field=name,
                expected="finite numbers everywhere",
                found=f"{int(np.sum(~np.isfinite(arr)))} NaN/inf values, the first {arr[idx]} at {where}",
                fix="fill or cut the gaps first (msdata.align), the model cannot integrate through NaN",
            )
        )


def resample_input(
    t: ArrayLike, omega: ArrayLike, f: ArrayLike, dt: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Resample ω and f onto the uniform grid ``t[0] + k·dt`` by linear interpolation (per axis).

    The grid ends at the last grid point not after ``t[-1]``. Linear interpolation matches the
    continuous-time input the accurate method assumes between samples; for inputs much faster than the
    model's dynamics (time constants ≥ 2 s) it does not change the MSI noticeably, but it does not
    low-pass filter either: downsampling a noisy signal aliases its noise.

    Parameters
    ----------
    t
        Sample times, (n,), s, strictly increasing (need not be uniform).
    omega, f
        Angular velocity (rad/s) and specific force (m/s²), (n, 3) or (b, n, 3), head axes.
    dt
        Step of the new grid, s, > 0.

    Returns
    -------
    t_new, omega_new, f_new
        (m,), (m, 3) or (b, m, 3), (m, 3) or (b, m, 3).

    >>> w = [[0, 0, 0], [0, 0, 1], [0, 0, 3]]
    >>> t2, w2, f2 = resample_input([0.0, 0.1, 0.3], w, [[0, 0, 9.81]] * 3, 0.1)
    >>> t2.round(12).tolist(), w2[:, 2].round(12).tolist()
    ([0.0, 0.1, 0.2, 0.3], [0.0, 1.0, 2.0, 3.0])
    """
    ta = _as_time(t)
    n = ta.size
    w = as_vectors("omega", "rad/s", omega, n)
    fa = as_vectors("f", "m/s²", f, n)
    step = check_step(dt)
    m = math.floor((ta[-1] - ta[0]) / step + 1e-9) + 1
    if m < 2:
        raise ParameterError(
            describe(
                "resampling step longer than the record",
                field="dt",
                expected=f"dt <= {ta[-1] - ta[0]:.6g} s (the record length)",
                found=f"{step!r} s",
            )
        )
    tn = ta[0] + np.arange(m) * step

    def interp(a: FloatArray) -> FloatArray:
        out = np.empty((*a.shape[:-2], m, 3))
        flat_in = a.reshape(-1, n, 3)
        flat_out = out.reshape(-1, m, 3)
        for i in range(flat_in.shape[0]):
            for j in range(3):
                flat_out[i, :, j] = np.interp(tn, ta, flat_in[i, :, j])
        return out

    return tn, interp(w), interp(fa)


def check_step(dt: Any) -> float:
    try:
        step = float(dt)
    except (TypeError, ValueError):
        step = float("nan")
    if not (math.isfinite(step) and step > 0):
        raise ParameterError(
            describe("invalid step", field="dt", expected="a finite step > 0 s", found=repr(dt))
        )
    return step


def _resolve_g0(g0: ArrayLike | str | None, f: FloatArray) -> FloatArray:
    """Initial gravity per series: the first sample of f (default), "upright" (0, 0, 9.81) or given."""
    batch_shape = f.shape[:-2]
    if g0 is None:
        out = np.array(f[..., 0, :])
        src = "f[..., 0, :] (first sample of f)"
    elif isinstance(g0, str):
        if g0 != "upright":
            raise ParameterError(
                describe(
                    "unknown g0",
                    field="g0",
                    expected="None, 'upright' or a (3,) vector, m/s²",
                    found=repr(g0),
                )
            )
        out = np.broadcast_to(np.array([0.0, 0.0, 9.81]), (*batch_shape, 3)).copy()
        src = "upright"
    else:
        arr = np.asarray(g0, dtype=np.float64)
        try:
            out = np.broadcast_to(arr, (*batch_shape, 3)).copy()
        except ValueError:
            raise ParameterError(
                describe(
                    "g0 has the wrong shape",
                    field="g0",
                    expected=f"(3,) or {(*batch_shape, 3)}, m/s²",
                    found=str(arr.shape),
                )
            ) from None
        src = "given"
    norms = np.linalg.norm(out, axis=-1)
    if not np.all(np.isfinite(out)) or np.any(norms <= 0):
        raise ParameterError(
            describe(
                "initial gravity g0 is not a usable vector",
                field="g0",
                expected="a finite non-zero vector (upright rest: (0, 0, 9.81) m/s²)",
                found=f"{out.reshape(-1, 3)[int(np.argmin(norms.reshape(-1)))]} from {src}",
            )
        )
    return out


# ---------------------------------------------------------------------------------------------- simulate


def simulate(
    t: ArrayLike,
    omega: ArrayLike,
    f: ArrayLike,
    params: str | ModelParams | Mapping[str, Any] = DEFAULT_PARAMS,
    method: Literal["rk4", "euler"] = "rk4",
    *,
    dt: float | None = None,
    g0: ArrayLike | Literal["upright"] | None = None,
    init: Literal["equilibrium", "converge"] = "equilibrium",
    converge_s: float = CONVERGE_S,
    n_jobs: int = 1,
    keep: Literal["all", "msi", "misc"] = "all",
    **overrides: float,
) -> SVCResult:
    """Run the 6-DOF SVC motion-sickness model on head motion (the options in full: the module's text).

    Parameters
    ----------
    t, omega, f
        Sample times, (n,), s, uniform (n >= 2); head angular velocity, rad/s, and specific force
        (f = a + g, (0, 0, +9.81) upright at rest), m/s², in head axes: (n, 3), or (b, n, 3) for a batch.
    params, **overrides
        Parameter set (name, :class:`~msdata.svc.SVCParams`, :class:`~msdata.svc.MISCParams` or mapping,
        :func:`~msdata.svc.get_params`; its class selects the structure) and single fields to change.
    method, dt
        ``"rk4"`` (default) or ``"euler"`` (the author's scheme); resample onto ``t[0] + k·dt`` first.
    g0
        Initial gravity in head axes, m/s²: ``None`` (first sample of ``f``), ``"upright"``, (3,), (b, 3).
    init, converge_s
        ``"equilibrium"`` (default) or the authors' ``"converge"`` (up to ``converge_s``, bit-identical).
    n_jobs, keep
        Threads for a batch (-1: all); ``"all"`` (default: v_s, v̂_s, Δv, Δa, Δω too), ``"msi"``, ``"misc"``.

    Returns
    -------
    SVCResult
        Output (``.msi`` % or ``.misc`` 0–10, both ``.output``), conflict |Δv| (m/s²), signals, settings.

    Raises
    ------
    ParameterError
        Unknown set, method, keep or init; non-physical parameters; non-finite input; shapes that do not
        match; n < 2; non-uniform ``t`` without ``dt``.

    Examples
    --------
    >>> t = np.arange(0, 60, 0.01)
    >>> f = np.zeros((t.size, 3)); f[:, 2] = 9.81; f[:, 1] = 2.0 * np.sin(2 * np.pi * 0.2 * t)
    >>> res = simulate(t, np.zeros_like(f), f)
    >>> bool(res.msi_end > 0), res.method, res.params.name
    (True, 'rk4', 'wada2018')
    """
    p = get_params(params, **overrides)
    _check_options(p, method, keep, init, converge_s, n_jobs)
    ta, w, fa, step, resampled, log = _prepare_input(t, omega, f, dt)
    g0a = _resolve_g0(g0, fa)
    run = _run(p, w, fa, g0a, step, method, init, converge_s, keep == "all", n_jobs, log)
    return _result(ta, w.ndim == 3, run, p, method, step, g0a, init, resampled, log)


def _run(
    p: ModelParams,
    w: FloatArray,
    fa: FloatArray,
    g0a: FloatArray,
    step: float,
    method: str,
    init: str,
    converge_s: float,
    keep_all: bool,
    n_jobs: int,
    log: list[str],
) -> tuple[FloatArray, FloatArray, list[FloatArray | None], FloatArray]:
    """Initial states and the integration of checked input, (n, 3) or (b, n, 3) (see :func:`_integrate`)."""
    n = w.shape[-2]
    structure = _structure_of(p)
    c = structure.constants(p.as_array())
    wb = np.ascontiguousarray(w.reshape(-1, n, 3))
    fb = np.ascontiguousarray(fa.reshape(-1, n, 3))
    x0 = _initial_states(structure, c, np.ascontiguousarray(g0a.reshape(-1, 3)), init, converge_s, log)
    log.append(
        f"SVC model, {structure.name} structure, parameters {p.name!r}, method {method!r} at "
        f"dt = {step:.9g} s, {n - 1} steps, |g| renormalised to |g0| after each step"
    )
    run = _integrate(wb, fb, step, c, x0, METHODS[method], keep_all, n_jobs, log)
    _check_final(run[3], wb, fb, w, fa)
    return run


def _result(
    ta: FloatArray,
    batch: bool,
    run: tuple[FloatArray, FloatArray, list[FloatArray | None], FloatArray],
    p: ModelParams,
    method: str,
    step: float,
    g0a: FloatArray,
    init: str,
    resampled: bool,
    log: list[str],
) -> SVCResult:
    """The :class:`SVCResult` of a run; a single series (``batch`` False) without its batch axis."""
    out, conflict, kept, xfinal = run

    def shape(a: FloatArray | None) -> FloatArray | None:
        return a if batch or a is None else a[0]

    sig = [shape(a) for a in kept]
    return SVCResult(
        t=ta,
        output=out if batch else out[0],
        conflict=conflict if batch else conflict[0],
        params=p,
        method=method,
        dt=step,
        g0=g0a if batch else g0a.reshape(3),
        v_s=sig[0],
        v_hat_s=sig[1],
        delta_v=sig[2],
        delta_a=sig[3],
        delta_omega=sig[4],
        init=init,
        resampled=resampled,
        log=tuple(log),
        state_end=xfinal if batch else xfinal[0],
    )


def continue_simulation(
    state: ArrayLike,
    omega: ArrayLike,
    f: ArrayLike,
    dt: float,
    params: str | ModelParams | Mapping[str, Any] = DEFAULT_PARAMS,
    method: Literal["rk4", "euler"] = "rk4",
) -> tuple[FloatArray, FloatArray]:
    """Integrate on from a model state (e.g. :attr:`SVCResult.state_end`) over uniform samples.

    Parameters
    ----------
    state
        The state at the first sample, (nstate,) (23 for the MSI sets, 22 for MISC).
    omega, f
        Head angular velocity (rad/s) and specific force (m/s²) at the samples, (n, 3), head axes.
    dt
        Sample step, s.
    params, method
        As :func:`simulate` (the set must be the one the state belongs to).

    Returns
    -------
    output, state_end
        The output (MSI %, or MISC) at each sample, (n,) (index 0 is the given state's), and the state
        at the last sample.
    """
    from msdata.svc import _kernels

    p = get_params(params)
    structure = _structure_of(p)
    x0 = _state_of(structure, p, state)
    n = np.asarray(omega).shape[0]
    w = as_vectors("omega", "rad/s", omega, n)
    fa = as_vectors("f", "m/s²", f, n)
    step = _check_positive("dt", dt)
    out, conflict = np.empty(n), np.empty(n)
    empty = np.empty((0, 3))
    xf = _kernels.run_series(
        np.ascontiguousarray(w),
        np.ascontiguousarray(fa),
        step,
        structure.constants(p.as_array()),
        x0,
        METHODS[method],
        False,
        out,
        conflict,
        empty,
        empty,
        empty,
        empty,
        empty,
    )
    return out, np.asarray(xf, dtype=np.float64)


def continue_at_rest(
    state: ArrayLike,
    f: ArrayLike,
    step: float,
    n: int,
    params: str | ModelParams | Mapping[str, Any] = DEFAULT_PARAMS,
    rtol: float = REST_RTOL,
) -> tuple[FloatArray, FloatArray]:
    """Integrate on from a model state at rest (ω = 0, the specific force ``f`` held) with adaptive steps.

    The steps adapt to the solution (Dormand–Prince 5(4) with error control, ``rtol`` relative to each
    state's deviation from the rest equilibrium of ``f``) and the output is read between them (the pair's
    dense output) at the times k·``step``, k = 0…n − 1, after the state's: the same continuous-time
    problem as :func:`continue_simulation` with constant input, at a few per cent of its cost for a
    rest of minutes.

    Parameters
    ----------
    state
        The state at time 0, (nstate,) (23 for the MSI sets, 22 for MISC).
    f
        Specific force held during the rest, (3,), m/s², head axes.
    step, n
        Output step, s (> 0), and number of outputs (≥ 1; the first is the given state's).
    params
        As :func:`simulate` (the set must be the one the state belongs to).
    rtol
        Tolerance (> 0).

    Returns
    -------
    output, state_end
        The output (MSI %, or MISC) at the n times, (n,), and the state at the last of them.
    """
    from msdata.svc import _kernels_rest

    p = get_params(params)
    structure = _structure_of(p)
    x0 = _state_of(structure, p, state)
    fa = as_vectors("f", "m/s²", np.reshape(np.asarray(f, dtype=np.float64), (1, 3)), 1)[0]
    h = _check_positive("step", step)
    tol = _check_positive("rtol", rtol)
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ParameterError(
            describe("invalid number of rest outputs", field="n", expected="an int ≥ 1", found=repr(n))
        )
    out = np.empty(int(n))
    xf, _, _ = _kernels_rest.rest_adaptive(
        structure.constants(p.as_array()), x0, float(fa[0]), float(fa[1]), float(fa[2]), h, tol, out
    )
    return out, np.asarray(xf, dtype=np.float64)


def _state_of(structure: Structure, p: ModelParams, state: ArrayLike) -> FloatArray:
    """``state`` as a contiguous float array, checked to be a state of ``structure``."""
    x0 = np.ascontiguousarray(state, dtype=np.float64)
    if x0.shape != (structure.nstate,):
        raise ParameterError(
            describe(
                "model state of the wrong size",
                field="state",
                expected=f"({structure.nstate},) for {structure.name} set {p.name!r}",
                found=str(x0.shape),
            )
        )
    return x0


def method_code(method: Any) -> int:
    """The kernels' code of an integration method of :data:`METHODS`; a :class:`ParameterError`
    naming the field and the choices for any other value."""
    if method not in METHODS:
        raise ParameterError(
            describe(
                "unknown SVC integration method",
                field="method",
                expected=" or ".join(repr(m) for m in METHODS),
                found=repr(method),
            )
        )
    return METHODS[method]


def _check_options(p: ModelParams, method: Any, keep: Any, init: Any, converge_s: Any, n_jobs: Any) -> None:
    """Validate the options of :func:`simulate` (``keep`` must name the set's own output)."""
    method_code(method)
    allowed = ("all", p.quantity)
    if keep not in allowed:
        raise ParameterError(
            describe(
                "unknown keep option" if keep not in KEEP else f"keep={keep!r} names the wrong output",
                field="keep",
                expected=" or ".join(map(repr, allowed)) + f" (set {p.name!r} predicts {p.quantity.upper()})",
                found=repr(keep),
            )
        )
    if init not in INITS:
        raise ParameterError(
            describe(
                "unknown init option", field="init", expected=" or ".join(map(repr, INITS)), found=repr(init)
            )
        )
    if init == "converge":
        _check_positive("converge_s", converge_s)
    if not isinstance(n_jobs, int | np.integer) or isinstance(n_jobs, bool) or n_jobs == 0 or n_jobs < -1:
        raise ParameterError(
            describe(
                "invalid n_jobs",
                field="n_jobs",
                expected="a positive int or -1 (all cores)",
                found=repr(n_jobs),
            )
        )


def _prepare_input(
    t: ArrayLike, omega: ArrayLike, f: ArrayLike, dt: float | None
) -> tuple[FloatArray, FloatArray, FloatArray, float, bool, list[str]]:
    """Validate times and vectors and resample if asked: (t, omega, f, step, resampled, log)."""
    ta, step, dev, kdev, tol = scan_time(t)
    n = ta.size
    # finiteness is checked after the run (a non-finite input always reaches the final state), except on
    # the resampling path, where error positions must refer to the caller's samples
    w = as_vectors("omega", "rad/s", omega, n, check_finite=dt is not None)
    fa = as_vectors("f", "m/s²", f, n, check_finite=dt is not None)
    if w.shape != fa.shape:
        raise ParameterError(
            describe(
                "omega and f have different shapes",
                field="f",
                expected=f"the shape of omega {w.shape}",
                found=str(fa.shape),
            )
        )
    log: list[str] = []
    resampled = False
    if dt is not None:
        want = check_step(dt)
        if dev <= tol and abs(step - want) <= _UNIFORM_RTOL * want:
            log.append(f"input already uniform at dt = {step:.9g} s; not resampled")
        else:
            steps_in = np.diff(ta)
            ta, w, fa = resample_input(ta, w, fa, want)
            step = want
            resampled = True
            log.append(
                f"input resampled by linear interpolation onto t0 + k*{want:.9g} s ({ta.size} samples; "
                f"input steps were {float(steps_in.min()):.6g}...{float(steps_in.max()):.6g} s)"
            )
    elif dev > tol:
        raise ParameterError(
            describe(
                "sample times are not uniform",
                field="t",
                expected=f"a constant step (mean step {step:.9g} s, tolerance {tol:.3g} s)",
                found=f"largest deviation {dev:.6g} s at step t[{kdev}] -> t[{kdev + 1}] "
                f"({ta[kdev]!r} -> {ta[kdev + 1]!r} s)",
                fix="pass dt=<step in s> to resample by linear interpolation, or call "
                "msdata.svc.resample_input(t, omega, f, dt) first",
            )
        )
    if not (np.all(np.isfinite(fa[..., 0, :])) and np.all(np.isfinite(w[..., 0, :]))):
        require_finite("omega", w)
        require_finite("f", fa)
    return ta, w, fa, step, resampled, log


def _structure_of(p: ModelParams) -> Structure:
    """The kernel structure of a parameter set (MSI: 23 states; MISC: 22 states)."""
    from msdata.svc import _kernels, _kernels_misc

    return _kernels_misc.MISC if isinstance(p, MISCParams) else _kernels.MSI


def _initial_states(
    structure: Structure, c: Any, g0: FloatArray, init: str, converge_s: float, log: list[str]
) -> FloatArray:
    """Initial states (b, nstate) for the gravities ``g0`` (b, 3): the rest equilibrium, or the
    authors' converging initialisation from it (see ``init`` of :func:`simulate`)."""
    from msdata.svc import _kernels

    x0 = structure.rest_state(g0)
    if init == "equilibrium":
        log.append("initial state: exact rest equilibrium for g0")
        return x0
    max_steps = max(1, round(converge_s / CONVERGE_DT_S))
    steps, changes = [], []
    for i in range(x0.shape[0]):
        n_i, change = _kernels.settle(c, x0[i], CONVERGE_DT_S, max_steps)
        steps.append(n_i)
        changes.append(change)
    gi = structure.g_slot
    x0[:, gi : gi + 3] = g0
    x0[:, list(structure.sickness_slots)] = 0.0
    stop = (
        "stopped at a fixed point (a step changed nothing)"
        if max(steps) < max_steps
        else f"last step changed the state by {max(changes):.3g}"
    )
    log.append(
        f"initial state: converged from the rest equilibrium by up to {max_steps} forward Euler steps at "
        f"{CONVERGE_DT_S:g} s with omega = 0, f = g0 ({max(steps)} steps, {stop}); then g = g0 and the "
        "sickness states set to 0"
    )
    return x0


def _integrate(
    wb: FloatArray,
    fb: FloatArray,
    step: float,
    c: Any,
    x0: FloatArray,
    code: int,
    keep_all: bool,
    n_jobs: int,
    log: list[str],
) -> tuple[FloatArray, FloatArray, list[FloatArray | None], FloatArray]:
    """Run the kernels on (b, n, 3) inputs: (output (b, n), conflict (b, n), the five kept signals
    (b, n, 3) or None each, final states (b, nstate))."""
    from msdata.svc import _kernels

    nser, m = wb.shape[0], wb.shape[1]
    out = np.empty((nser, m))
    conflict = np.empty((nser, m))
    nk = m if keep_all else 0
    sig = [np.empty((nser if keep_all else 1, nk, 3)) for _ in range(5)]
    xfinal = np.empty_like(x0)
    if nser > 1 and n_jobs != 1:
        import numba

        avail = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
        threads = avail if n_jobs == -1 else min(int(n_jobs), avail)
        prev = numba.get_num_threads()
        numba.set_num_threads(threads)
        try:
            _kernels.run_batch(
                wb, fb, step, c, x0, code, keep_all, out, conflict,
                sig[0], sig[1], sig[2], sig[3], sig[4], xfinal,
            )  # fmt: skip
        finally:
            numba.set_num_threads(prev)
        log.append(f"batch of {nser} series on {threads} threads")
    else:
        for i in range(nser):
            j = i if keep_all else 0
            xfinal[i] = _kernels.run_series(
                wb[i], fb[i], step, c, x0[i], code, keep_all, out[i], conflict[i],
                sig[0][j], sig[1][j], sig[2][j], sig[3][j], sig[4][j],
            )  # fmt: skip
    kept: list[FloatArray | None] = list(sig) if keep_all else [None] * 5
    return out, conflict, kept, xfinal


def _check_final(xfinal: FloatArray, wb: FloatArray, fb: FloatArray, w: FloatArray, fa: FloatArray) -> None:
    """Input finiteness, checked through the final states (see ``_kernels.run_series``)."""
    if not (
        np.all(np.isfinite(xfinal)) and np.all(np.isfinite(wb[:, -1])) and np.all(np.isfinite(fb[:, -1]))
    ):
        require_finite("omega", w)
        require_finite("f", fa)
        raise DataQualityError(  # pragma: no cover - finite input cannot diverge for valid parameters
            describe(
                "the SVC model diverged",
                expected="finite states",
                found="non-finite final state",
                fix="report this with the input that caused it",
            )
        )


def _check_positive(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = float("nan")
    if not (math.isfinite(v) and v > 0):
        raise ParameterError(
            describe(f"invalid {name}", field=name, expected="a finite duration > 0 s", found=repr(value))
        )
    return v
